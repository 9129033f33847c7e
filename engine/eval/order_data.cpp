// Order-model data from the corpus and its held-out evaluation; see order_data.hpp.
#include "eval/order_data.hpp"

#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <numeric>
#include <random>

#include "decompose/steps.hpp"
#include "eval/decompose_bench.hpp"
#include "eval/eval.hpp"
#include "math/parallel.hpp"

namespace shufa::eval {

std::vector<order::StrokeShape> truthShapes(const corpus::GroundTruth& truth,
                                            const decompose::DecomposeParams& params) {
  std::vector<order::StrokeShape> shapes;
  for (const cv::Mat& mask : truth.stroke_masks) {
    order::StrokeShape shape{mask,
                             decompose::scanSkeleton(mask, params.paper.skeleton_rho_threshold)};
    const std::vector<double> widths = decompose::widthProfile(mask, shape.skeleton);
    if (decompose::runsBackwards(shape.skeleton, widths, params)) {
      std::reverse(shape.skeleton.begin(), shape.skeleton.end());
    }
    shapes.push_back(std::move(shape));
  }
  return shapes;
}

std::vector<order::OrderExample> orderExamples(const corpus::Corpus& corpus, int top_n, int size_px,
                                               int threads) {
  const std::vector<std::string> characters = corpus.topCharacters(top_n);
  std::vector<order::OrderExample> examples(characters.size());
  math::parallelFor(characters.size(), threads, [&](size_t i) {
    examples[i].character = characters[i];
    try {
      examples[i].strokes = truthShapes(corpus.render(characters[i], size_px));
    } catch (const corpus::CorpusError&) {
      examples[i].strokes.clear();  // no outline data: nothing to learn from
    }
  });
  std::erase_if(examples, [](const order::OrderExample& e) { return e.strokes.empty(); });
  return examples;
}

std::vector<order::OrderExample> decomposedOrderExamples(const corpus::Corpus& corpus, int top_n,
                                                         int size_px, int threads,
                                                         const decompose::DecomposeParams& params) {
  const std::vector<std::string> characters = corpus.topCharacters(top_n);
  std::vector<std::array<order::OrderExample, 2>> found(characters.size());
  math::parallelFor(characters.size(), threads, [&](size_t i) {
    corpus::GroundTruth truth;
    try {
      truth = corpus.render(characters[i], size_px);
    } catch (const corpus::CorpusError&) {
      return;
    }
    const std::array<const cv::Mat*, 2> inputs = {&truth.outline_image, &truth.font_image};
    for (size_t k = 0; k < inputs.size(); ++k) {
      if (inputs[k]->empty()) continue;
      decompose::DecompositionResult result;
      try {
        result = decompose::decompose(*inputs[k], params);
      } catch (const decompose::DecomposeError&) {
        continue;
      }
      std::vector<cv::Mat> masks;
      for (const auto& stroke : result.strokes) masks.push_back(stroke.mask_input);
      const CharacterScore score = scoreCharacter(masks, truth.stroke_masks);
      if (!score.exact()) continue;
      const std::vector<order::StrokeShape> shapes = order::shapesOf(result);
      found[i][k].character = characters[i];
      for (int predicted : score.truth_to_predicted)
        found[i][k].strokes.push_back(shapes[predicted]);
    }
  });
  std::vector<order::OrderExample> examples;
  for (auto& pair : found) {
    for (auto& example : pair) {
      if (!example.strokes.empty()) examples.push_back(std::move(example));
    }
  }
  return examples;
}

namespace {

struct OrderTally {
  long characters = 0, exact = 0, tau_characters = 0, pairs = 0, correct_pairs = 0;
  double tau_sum = 0;

  void add(const std::vector<int>& predicted) {
    ++characters;
    // predicted lists truth indices in predicted order; position[t] is where t landed.
    std::vector<int> position(predicted.size());
    for (size_t p = 0; p < predicted.size(); ++p) position[predicted[p]] = static_cast<int>(p);
    const auto [concordant, discordant] = concordantPairs(position);
    if (discordant == 0) ++exact;
    if (concordant + discordant > 0) {
      tau_sum += static_cast<double>(concordant - discordant) / (concordant + discordant);
      ++tau_characters;
    }
    pairs += concordant + discordant;
    correct_pairs += concordant;
  }

  nlohmann::json toJson() const {
    auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
    return {{"characters", characters},
            {"order_exact_rate", ratio(exact, characters)},
            {"mean_kendall_tau", ratio(tau_sum, tau_characters)},
            {"pair_accuracy", ratio(correct_pairs, pairs)}};
  }
};

/// A fixed shuffle of 0..n-1 (Fisher-Yates on mt19937, whose output the standard fixes).
std::vector<int> shuffledIndices(size_t n, std::mt19937* random) {
  std::vector<int> indices(n);
  std::iota(indices.begin(), indices.end(), 0);
  for (size_t i = n; i > 1; --i) std::swap(indices[i - 1], indices[(*random)() % i]);
  return indices;
}

/// Orders the strokes as given in a shuffled list and answers in their original indices:
/// the examples come in ground-truth order, which a ranking that keeps ties in input order
/// would otherwise be rewarded for.
std::vector<int> orderShuffled(
    const std::vector<order::StrokeShape>& strokes,
    const std::function<std::vector<int>(const std::vector<order::StrokeShape>&)>& rank,
    std::mt19937* random) {
  const std::vector<int> shuffled = shuffledIndices(strokes.size(), random);
  std::vector<order::StrokeShape> presented;
  for (int index : shuffled) presented.push_back(strokes[index]);
  std::vector<int> ranked = rank(presented);
  for (int& index : ranked) index = shuffled[index];
  return ranked;
}

}  // namespace

nlohmann::json heldOutOrderReport(const std::vector<order::OrderExample>& examples,
                                  const order::StrokeOrderModel& model) {
  OrderTally overall, reading;
  std::mt19937 random(20261215);
  std::map<std::string, OrderTally> buckets;
  for (const auto& example : examples) {
    const int fold = core::foldOf(example.character, model.folds());
    const std::vector<int> predicted = orderShuffled(
        example.strokes, [&](const auto& strokes) { return model.order(strokes, fold); }, &random);
    overall.add(predicted);
    buckets[strokeCountBucket(static_cast<int>(example.strokes.size()))].add(predicted);
    reading.add(orderShuffled(example.strokes, order::readingOrder, &random));
  }
  nlohmann::json by_count = nlohmann::json::object();
  for (const auto& [bucket, tally] : buckets) by_count[bucket] = tally.toJson();
  nlohmann::json report = overall.toJson();
  report["folds"] = model.folds();
  report["by_stroke_count"] = by_count;
  report["reading_rule"] = reading.toJson();
  return report;
}

}  // namespace shufa::eval
