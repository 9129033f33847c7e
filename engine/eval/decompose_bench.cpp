// Decomposition benchmark over the ground-truth corpus; see decompose_bench.hpp.
#include "eval/decompose_bench.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <exception>
#include <map>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <tuple>

#include "decompose/bridge_trees.hpp"
#include "decompose/params.hpp"
#include "eval/degrade.hpp"
#include "eval/eval.hpp"

namespace shufa::eval {

std::string strokeCountBucket(int truth_strokes) {
  if (truth_strokes <= 4) return "1-4";
  if (truth_strokes <= 8) return "5-8";
  if (truth_strokes <= 12) return "9-12";
  return "13+";
}

bool inPaperDomain(const decompose::DecompositionResult& outline_result) {
  return outline_result.cross_corners.size() <= 5 && outline_result.hole_count == 0;
}

namespace {

constexpr const char* kBuckets[] = {"1-4", "5-8", "9-12", "13+"};
constexpr const char* kOutline = "outline";
constexpr const char* kFont = "font";
constexpr size_t kFailureExamples = 10;

enum class Problem { kNone, kFailure, kError };

/// One character on one input set.
struct InputOutcome {
  bool attempted = false;  ///< False when the input does not exist (no font glyph).
  CharacterScore score;
  double ms = 0;
  Problem problem = Problem::kNone;
  std::string message;
};

struct CharacterOutcome {
  std::string character;
  int rank = 0;
  bool skipped = false;  ///< Ground truth could not be rendered.
  std::string skip_reason;
  int truth_strokes = 0;
  bool in_domain = false;
  std::vector<InputOutcome> inputs;  ///< Parallel to options.inputs.
};

/// Decomposes one image (timing only the decompose call) and scores it. Errors become
/// zero predicted strokes so one bad character cannot stop a 3500-character run.
InputOutcome runInput(const cv::Mat& image, const std::vector<cv::Mat>& truth, int fold,
                      const decompose::DecomposeParams& params, const DecomposeBenchStages& stages,
                      const DecomposeBenchOptions& options, bool* in_domain) {
  InputOutcome outcome;
  outcome.attempted = true;
  auto fail = [&](Problem problem, const char* message) {
    outcome.problem = problem;
    outcome.message = message;
    outcome.score = scoreCharacter({}, truth, options.min_iou);
  };
  using Clock = std::chrono::steady_clock;
  auto elapsedMs = [](Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  };

  decompose::DecompositionResult result;
  const Clock::time_point start = Clock::now();
  try {
    result = stages.decompose(image, params);
    order::orderStrokes(result, options.order_model, fold);
    outcome.ms = elapsedMs(start);
  } catch (const decompose::DecomposeError& error) {
    outcome.ms = elapsedMs(start);
    fail(Problem::kFailure, error.what());
    return outcome;
  } catch (const std::exception& error) {
    outcome.ms = elapsedMs(start);
    fail(Problem::kError, error.what());
    return outcome;
  }
  if (in_domain != nullptr) {
    // Membership is the paper's own limit, so it is judged by the paper's method whatever
    // method is benchmarked (untimed).
    if (options.params.method == decompose::Method::kPaper) {
      *in_domain = inPaperDomain(result);
    } else {
      decompose::DecomposeParams paper = params;
      paper.method = decompose::Method::kPaper;
      try {
        *in_domain = inPaperDomain(stages.decompose(image, paper));
      } catch (const std::exception&) {
        *in_domain = false;
      }
    }
  }

  try {
    std::vector<cv::Mat> predicted;
    predicted.reserve(result.strokes.size());
    for (const decompose::Stroke& stroke : result.strokes) predicted.push_back(stroke.mask_input);
    outcome.score = scoreCharacter(predicted, truth, options.min_iou);
  } catch (const std::exception& error) {
    // E.g. masks not in the input frame: a decomposer contract bug, reported as an error.
    fail(Problem::kError, error.what());
  }
  return outcome;
}

CharacterOutcome evaluateCharacter(const std::string& character, const DecomposeBenchStages& stages,
                                   const DecomposeBenchOptions& options) {
  CharacterOutcome outcome;
  outcome.character = character;
  outcome.inputs.resize(options.inputs.size());
  corpus::GroundTruth truth;
  try {
    truth = stages.render(character);
  } catch (const std::exception& error) {
    outcome.skipped = true;
    outcome.skip_reason = error.what();
    return outcome;
  }
  outcome.rank = truth.rank;
  outcome.truth_strokes = static_cast<int>(truth.stroke_masks.size());

  // The outline decomposition decides domain membership for every input set, so it runs
  // even when only the font is benchmarked. A failed decomposition is not in the domain.
  const int fold = options.order_model ? core::foldOf(character, options.order_model->folds()) : -1;
  // The bridge check learnt from these characters: each is judged by the trees of the fold
  // that never saw it.
  decompose::DecomposeParams params = options.params;
  if (params.bridges.bridge_model_fold < 0) {
    params.bridges.bridge_model_fold =
        core::foldOf(character, decompose::shippedBridgeTrees().folds());
  }
  const InputOutcome outline = runInput(truth.outline_image, truth.stroke_masks, fold, params,
                                        stages, options, &outcome.in_domain);
  corpus::GroundTruth page_truth;
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    const std::string& input = options.inputs[i];
    if (input == kOutline) {
      outcome.inputs[i] = outline;
    } else if (input == kFont) {
      if (!truth.font_image.empty()) {
        outcome.inputs[i] =
            runInput(truth.font_image, truth.stroke_masks, fold, params, stages, options, nullptr);
      }
    } else {
      // A page that cannot be made counts as "no input" for this set, not a stopped run.
      DegradedPage page;
      try {
        if (page_truth.stroke_masks.empty()) page_truth = stages.render_page(character);
        // One page per character and set, the same on every run.
        const std::uint64_t seed =
            static_cast<std::uint64_t>(core::foldOf(character, 1 << 30)) * 31 + i;
        page = degradePage(page_truth, degradationsOf(input), seed, options.page_size_px);
      } catch (const std::exception&) {
        continue;
      }
      outcome.inputs[i] =
          runInput(page.image, page.stroke_masks, fold, params, stages, options, nullptr);
    }
  }
  return outcome;
}

void validate(const DecomposeBenchOptions& options, const DecomposeBenchStages& stages) {
  if (options.method != decompose::methodName(options.params.method)) {
    throw std::invalid_argument("method '" + options.method + "' does not match params.method '" +
                                decompose::methodName(options.params.method) + "'");
  }
  if (options.inputs.empty()) throw std::invalid_argument("no input sets to benchmark");
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    const std::string& name = options.inputs[i];
    const auto& degraded = degradedInputSets();
    const bool is_degraded = std::find(degraded.begin(), degraded.end(), name) != degraded.end();
    if (name != kOutline && name != kFont && !is_degraded) {
      throw std::invalid_argument("unknown input set '" + name +
                                  "' (outline, font, page, a degradation, or combined)");
    }
    if (is_degraded && !stages.render_page) {
      throw std::invalid_argument("input set '" + name + "' needs a page renderer");
    }
    if (std::find(options.inputs.begin(), options.inputs.begin() + i, name) !=
        options.inputs.begin() + i) {
      throw std::invalid_argument("input set '" + name + "' given twice");
    }
  }
  if (options.threads < 1) throw std::invalid_argument("threads must be at least 1");
  if (!(options.min_iou >= 0 && options.min_iou <= 1)) {
    throw std::invalid_argument("min_iou must be in [0, 1]");
  }
  if (options.render_size_px < 1) throw std::invalid_argument("render size must be positive");
  if (options.page_glyph_px < 1 || options.page_glyph_px >= options.page_size_px) {
    throw std::invalid_argument("page_glyph_px must be positive and below page_size_px");
  }
  if (options.worst_count < 0) throw std::invalid_argument("worst_count must not be negative");
  if (!stages.render || !stages.decompose) {
    throw std::invalid_argument("benchmark stages missing");
  }
}

const char* problemName(Problem problem) {
  switch (problem) {
    case Problem::kFailure:
      return "failure";
    case Problem::kError:
      return "error";
    case Problem::kNone:
      break;
  }
  return "none";
}

double meanIoUOf(const CharacterScore& score) {
  return score.truth_strokes > 0 ? score.iou_sum / score.truth_strokes : 0.0;
}

nlohmann::json characterJson(const CharacterOutcome& character, const InputOutcome& input) {
  nlohmann::json entry = {
      {"character", character.character},
      {"rank", character.rank},
      {"truth_strokes", input.score.truth_strokes},
      {"predicted_strokes", input.score.predicted_strokes},
      {"matched", input.score.matched},
      {"exact", input.score.exact()},
      {"mean_iou", meanIoUOf(input.score)},
      {"ms", input.ms},
      {"in_domain", character.in_domain},
  };
  if (input.problem != Problem::kNone) {
    entry["problem"] = problemName(input.problem);
    entry["message"] = input.message;
  }
  return entry;
}

nlohmann::json inputReport(const std::vector<CharacterOutcome>& outcomes, size_t input,
                           const DecomposeBenchOptions& options) {
  Aggregate overall, in_domain, outside;
  std::map<std::string, Aggregate> buckets;
  long failures = 0, errors = 0, no_input = 0;
  nlohmann::json failure_examples = nlohmann::json::array();
  std::vector<size_t> attempted;
  for (size_t c = 0; c < outcomes.size(); ++c) {
    const CharacterOutcome& character = outcomes[c];
    if (character.skipped) continue;
    const InputOutcome& outcome = character.inputs[input];
    if (!outcome.attempted) {
      ++no_input;
      continue;
    }
    attempted.push_back(c);
    overall.add(outcome.score, outcome.ms);
    buckets[strokeCountBucket(outcome.score.truth_strokes)].add(outcome.score, outcome.ms);
    (character.in_domain ? in_domain : outside).add(outcome.score, outcome.ms);
    if (outcome.problem == Problem::kFailure) ++failures;
    if (outcome.problem == Problem::kError) ++errors;
    if (outcome.problem != Problem::kNone && failure_examples.size() < kFailureExamples) {
      failure_examples.push_back({{"character", character.character},
                                  {"problem", problemName(outcome.problem)},
                                  {"message", outcome.message}});
    }
  }

  // Worst first: not exact, then lowest mean IoU, then furthest stroke count; ties keep
  // frequency order so the list is stable between runs.
  auto key = [&](size_t c) {
    const CharacterScore& s = outcomes[c].inputs[input].score;
    return std::make_tuple(s.exact(), meanIoUOf(s),
                           -std::abs(s.predicted_strokes - s.truth_strokes));
  };
  std::stable_sort(attempted.begin(), attempted.end(),
                   [&](size_t a, size_t b) { return key(a) < key(b); });
  nlohmann::json worst = nlohmann::json::array();
  for (size_t i = 0; i < attempted.size() && static_cast<int>(i) < options.worst_count; ++i) {
    const CharacterOutcome& character = outcomes[attempted[i]];
    worst.push_back(characterJson(character, character.inputs[input]));
  }

  nlohmann::json by_stroke_count = nlohmann::json::object();
  for (const char* bucket : kBuckets) by_stroke_count[bucket] = buckets[bucket].toJson();
  return {
      {"overall", overall.toJson()},
      {"by_stroke_count", by_stroke_count},
      {"by_domain", {{"in_domain", in_domain.toJson()}, {"outside", outside.toJson()}}},
      {"failures", failures},
      {"errors", errors},
      {"no_input", no_input},
      {"failure_examples", failure_examples},
      {"worst", worst},
  };
}

}  // namespace

nlohmann::json runDecomposeBench(const std::vector<std::string>& characters,
                                 const DecomposeBenchStages& stages,
                                 const DecomposeBenchOptions& options) {
  validate(options, stages);
  const int total = static_cast<int>(characters.size());
  std::vector<CharacterOutcome> outcomes(characters.size());

  // Workers take the next character index; each writes only its own outcome slot, and
  // the report is built afterwards in character order, so the result does not depend on
  // the thread count (timings aside).
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;  // guards first_error, done and the progress callback
  std::exception_ptr first_error;
  int done = 0;
  auto work = [&] {
    while (!stop.load()) {
      const size_t index = next.fetch_add(1);
      if (index >= characters.size()) break;
      try {
        outcomes[index] = evaluateCharacter(characters[index], stages, options);
        if (options.progress) {
          std::lock_guard lock(mutex);
          options.progress(++done, total);
        }
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!first_error) first_error = std::current_exception();
        stop = true;
      }
    }
  };

  const auto start = std::chrono::steady_clock::now();
  const int workers = std::clamp(options.threads, 1, std::max(1, total));
  if (workers == 1) {
    work();
  } else {
    std::vector<std::thread> threads;
    threads.reserve(workers);
    for (int t = 0; t < workers; ++t) threads.emplace_back(work);
    for (std::thread& thread : threads) thread.join();
  }
  if (first_error) std::rethrow_exception(first_error);
  const double wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  long in_domain = 0, outside = 0;
  nlohmann::json skipped = nlohmann::json::array();
  for (const CharacterOutcome& outcome : outcomes) {
    if (outcome.skipped) {
      skipped.push_back({{"character", outcome.character}, {"message", outcome.skip_reason}});
    } else {
      ++(outcome.in_domain ? in_domain : outside);
    }
  }

  nlohmann::json inputs = nlohmann::json::object();
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    inputs[options.inputs[i]] = inputReport(outcomes, i, options);
  }
  return {
      {"benchmark", "decompose"},
      {"method", options.method},
      {"characters", total},
      {"characters_scored", total - static_cast<long>(skipped.size())},
      {"threads", workers},
      {"min_iou", options.min_iou},
      {"render_size_px", options.render_size_px},
      {"params", decompose::paramsJson(options.params)},
      {"order", options.order_model ? "model, fold that never saw the character" : "reading rule"},
      {"wall_seconds", wall_seconds},
      {"domain",
       {{"rule", "outline decomposition: cross_corners <= 5 and hole_count == 0"},
        {"in_domain", in_domain},
        {"outside", outside}}},
      {"input_sets", options.inputs},
      {"inputs", inputs},
      {"skipped", skipped},
  };
}

nlohmann::json runDecomposeBench(const corpus::Corpus& corpus,
                                 const DecomposeBenchOptions& options) {
  if (options.top_n < 1) throw std::invalid_argument("top_n must be at least 1");
  const int size = options.render_size_px, glyph = options.page_glyph_px;
  DecomposeBenchStages stages;
  stages.render = [&corpus, size](const std::string& character) {
    return corpus.render(character, size);
  };
  stages.render_page = [&corpus, glyph](const std::string& character) {
    return corpus.render(character, glyph);
  };
  stages.decompose = [](const cv::Mat& image, const decompose::DecomposeParams& params) {
    return decompose::decompose(image, params);
  };
  nlohmann::json report = runDecomposeBench(corpus.topCharacters(options.top_n), stages, options);
  report["top_n"] = options.top_n;
  return report;
}

}  // namespace shufa::eval
