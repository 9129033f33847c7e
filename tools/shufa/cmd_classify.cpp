// shufa train classifier: the libsvm stroke classifier from the corpus (ground-truth
// medians and decomposed strokes of the most frequent characters); shufa classify: the
// strokes of an image, named.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "args.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "eval/classify_bench.hpp"
#include "eval/classify_data.hpp"
#include "learn/classify.hpp"
#include "learn/dataset.hpp"
#include "style/style.hpp"

namespace shufa::cli {
namespace {

constexpr const char* kTrainUsage =
    "usage: shufa train classifier --out FILE [--labels full|five] [--top N] [--c C]\n"
    "                              [--gamma G] [--grid] [--sources LIST] [--threads N]\n"
    "  --out FILE      model file\n"
    "  --labels SET    full: cnchar's stroke names (default); five: the paper's five classes\n"
    "  --top N         the N most frequent characters (default 3500, at most 3500: rarer\n"
    "                  characters are kept for independent evaluation)\n"
    "  --c C, --gamma G  RBF C-SVC parameters (default 32 and 16, chosen by --grid on the\n"
    "                  top 3,500; the paper's are 1 and 0.04 on its own feature scale)\n"
    "  --grid          choose C and gamma by 3-fold cross-validation split by character\n"
    "                  (over 2^-1..2^9 and 2^-3..2^7) before training\n"
    "  --sources LIST  training strokes, a comma list of: medians (ground truth), decomposed\n"
    "                  (strokes decompose() finds, labeled by the truth stroke they match);\n"
    "                  default both\n"
    "  --threads N     worker threads for the data and the grid (default 2)\n"
    "  --dataset FILE  also write the training strokes as a JSON data set (docs/api.md)\n"
    "  --report FILE   also write the training report (JSON) there\n"
    "  --style NAME    also train on a style's strokes (gestures), each under its type;\n"
    "                  may be given more than once (NAME or a FILE, see shufa style)\n";

constexpr const char* kBenchUsage =
    "usage: shufa bench classify [--top N] [--input outline|font] [--threads N] [--c C]\n"
    "                            [--gamma G] [--sources LIST] [--json FILE|-]\n"
    "  trains on the characters of 4 of 5 folds (split by character) and measures on the\n"
    "  fifth: five classes and the full taxonomy, on ground-truth medians and end to end on\n"
    "  decomposed strokes (each labeled by the ground-truth stroke it matches), and the\n"
    "  paper's protocol (20 training and 10 test strokes per class)\n"
    "  --top N      the N most frequent characters (default 3500, at most 3500)\n"
    "  --input SET  the image decomposed: outline (default) or font\n"
    "  --sources LIST  training strokes: medians, decomposed (default, as the shipped model)\n"
    "                  or both\n";

constexpr const char* kClassifyUsage =
    "usage: shufa classify IMAGE [--model FILE] [--method bridges|paper]\n"
    "  prints each stroke's type, five-class label and confidence as JSON\n"
    "  --model FILE   classifier (default: the one the build trained)\n";

struct TrainOptions {
  std::string out;
  learn::LabelSet labels = learn::LabelSet::kFull;
  int top_n = 3500;
  learn::SvmParams svm{32, 16};
  bool grid = false;
  bool medians = true, decomposed = true;
  int threads = 2;
  std::string report;
  std::string dataset;
  std::vector<std::string> styles;
};

/// "medians", "decomposed" or both, comma separated: which training strokes to use.
std::pair<bool, bool> parseSources(const std::string& value) {
  if (value == "medians") return {true, false};
  if (value == "decomposed") return {false, true};
  if (value == "medians,decomposed" || value == "decomposed,medians") return {true, true};
  throw std::invalid_argument("--sources is a comma list of medians, decomposed; got '" + value +
                              "'");
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path);
}

TrainOptions parseTrain(const std::vector<std::string>& words) {
  TrainOptions options;
  for (size_t i = 1; i < words.size(); ++i) {
    const std::string& option = words[i];
    if (option == "--grid") {
      options.grid = true;
      continue;
    }
    if (i + 1 >= words.size()) throw std::invalid_argument(option + " needs a value");
    const std::string& value = words[++i];
    if (option == "--out") {
      options.out = value;
    } else if (option == "--labels") {
      options.labels = learn::parseLabelSet(value);
    } else if (option == "--top") {
      options.top_n = requirePositiveInt(option, value);
    } else if (option == "--c") {
      options.svm.c = requirePositiveNumber(option, value);
    } else if (option == "--gamma") {
      options.svm.gamma = requirePositiveNumber(option, value);
    } else if (option == "--threads") {
      options.threads = requirePositiveInt(option, value);
    } else if (option == "--sources") {
      std::tie(options.medians, options.decomposed) = parseSources(value);
    } else if (option == "--report") {
      options.report = value;
    } else if (option == "--dataset") {
      options.dataset = value;
    } else if (option == "--style") {
      options.styles.push_back(value);
    } else {
      throw std::invalid_argument("unknown option '" + option + "'");
    }
  }
  if (options.out.empty()) throw std::invalid_argument("--out FILE is required");
  requireTuningTop(options.top_n);
  return options;
}

nlohmann::json gridJson(const learn::GridSearchResult& result) {
  nlohmann::json grid = nlohmann::json::array();
  for (const auto& p : result.grid)
    grid.push_back({{"c", p.c}, {"gamma", p.gamma}, {"accuracy", p.accuracy}});
  return {
      {"best",
       {{"c", result.best.c}, {"gamma", result.best.gamma}, {"accuracy", result.best.accuracy}}},
      {"grid", grid}};
}

}  // namespace

int runTrainClassifier(const std::vector<std::string>& words) {
  if (words.size() > 1 && (words[1] == "--help" || words[1] == "-h")) {
    std::cout << kTrainUsage;
    return 0;
  }
  TrainOptions options;
  try {
    options = parseTrain(words);
  } catch (const std::exception& error) {
    std::cerr << "shufa train: " << error.what() << "\n";
    return 2;
  }
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto data = eval::classifyData(corpus, corpus.topCharacters(options.top_n), {}, "outline",
                                       options.threads);
  std::vector<learn::LabeledStroke> strokes;
  if (options.medians) strokes = data.medians;
  if (options.decomposed)
    strokes.insert(strokes.end(), data.decomposed.begin(), data.decomposed.end());
  for (const std::string& name : options.styles) {
    const style::Style s = style::readStyle(style::findStyleFile(name, style::userStylesDir("")));
    for (const auto& [type, stroke] : s.strokes) {
      std::vector<cv::Point2d> points;
      for (const auto& p : stroke.points) points.push_back(p * learn::FeatureParams{}.scale_px);
      strokes.push_back({learn::strokeFeatures(points), core::primitiveOf(type), "", "gesture"});
    }
  }
  strokes = learn::withLabels(strokes, options.labels);
  if (!options.dataset.empty()) {
    const std::string name =
        "corpus: strokes of the " + std::to_string(options.top_n) + " most frequent characters";
    writeText(options.dataset, learn::datasetToJson(strokes, name).dump() + "\n");
  }
  nlohmann::json report = {{"characters", data.characters},
                           {"strokes", strokes.size()},
                           {"labels", learn::labelSetName(options.labels)}};
  if (options.grid) {
    learn::GridSearchParams grid;
    grid.log2_c = {-1, 1, 3, 5, 7, 9};
    grid.log2_gamma = {-3, -1, 1, 3, 5, 7};
    grid.folds = 3;
    grid.threads = options.threads;
    std::fprintf(stderr, "grid search over %zu points, %d folds, %zu strokes\n",
                 grid.log2_c.size() * grid.log2_gamma.size(), grid.folds, strokes.size());
    const auto result = learn::gridSearch(strokes, grid, options.svm);
    options.svm.c = result.best.c;
    options.svm.gamma = result.best.gamma;
    report["grid_search"] = gridJson(result);
  }
  std::fprintf(stderr, "training on %zu strokes of %d characters (C %g, gamma %g)\n",
               strokes.size(), data.characters, options.svm.c, options.svm.gamma);
  const auto start = std::chrono::steady_clock::now();
  const auto model = learn::StrokeClassifier::train(strokes, options.svm, options.labels);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  model.save(options.out);
  report["c"] = options.svm.c;
  report["gamma"] = options.svm.gamma;
  report["classes"] = model.classes();
  report["support_vectors"] = model.supportVectors();
  report["training_seconds"] = seconds;
  report["model"] = options.out;
  std::printf("%s\n", report.dump(2).c_str());
  if (!options.report.empty()) writeText(options.report, report.dump(2) + "\n");
  return 0;
}

int runBenchClassify(int argc, char** argv) {
  std::vector<std::string> words(argv + 1, argv + argc);
  int top_n = 3500, threads = 2;
  std::string input = "outline", json_path;
  eval::ClassifyBenchOptions options;
  try {
    for (size_t i = 0; i < words.size(); ++i) {
      if (words[i] == "--help" || words[i] == "-h") {
        std::cout << kBenchUsage;
        return 0;
      }
      if (i + 1 >= words.size()) throw std::invalid_argument(words[i] + " needs a value");
      const std::string& option = words[i];
      const std::string& value = words[++i];
      if (option == "--top") {
        top_n = requirePositiveInt(option, value);
      } else if (option == "--threads") {
        threads = requirePositiveInt(option, value);
      } else if (option == "--input") {
        if (value != "outline" && value != "font") {
          throw std::invalid_argument("--input is outline or font, got '" + value + "'");
        }
        input = value;
      } else if (option == "--c") {
        options.svm.c = requirePositiveNumber(option, value);
      } else if (option == "--gamma") {
        options.svm.gamma = requirePositiveNumber(option, value);
      } else if (option == "--json") {
        json_path = value;
      } else if (option == "--sources") {
        const auto [medians, decomposed] = parseSources(value);
        options.train_medians = medians;
        options.train_decomposed = decomposed;
      } else {
        throw std::invalid_argument("unknown option '" + option + "'");
      }
    }
    requireTuningTop(top_n);
  } catch (const std::exception& error) {
    std::cerr << "shufa bench: " << error.what() << "\n";
    return 2;
  }
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto data = eval::classifyData(corpus, corpus.topCharacters(top_n), {}, input, threads);
  const auto report = eval::runClassifyBench(data, options);
  std::printf("classify benchmark: %d characters (%s input), train folds != %d, test fold %d\n",
              data.characters, input.c_str(), options.test_fold, options.test_fold);
  std::printf("  %-28s %9s %8s %9s %10s\n", "model / test set", "strokes", "accuracy", "train-s",
              "predict-us");
  auto row = [&](const std::string& name, const nlohmann::json& model, const std::string& set) {
    std::printf("  %-28s %9ld %8.4f %9.1f %10.1f\n", name.c_str(),
                model[set]["strokes"].get<long>(), model[set]["accuracy"].get<double>(),
                model["training_seconds"].get<double>(),
                model["predict_us_per_stroke"].get<double>());
  };
  row("five: medians", report["five"], "medians");
  row("five: end to end", report["five"], "end_to_end");
  row("full: medians", report["full"], "medians");
  row("full: end to end", report["full"], "end_to_end");
  row("paper protocol (ours)", report["paper_protocol"]["ours"], "test");
  row("paper protocol (C 1, g .04)", report["paper_protocol"]["paper_parameters"], "test");
  if (json_path == "-") {
    std::printf("%s\n", report.dump(2).c_str());
  } else if (!json_path.empty()) {
    writeText(json_path, report.dump(2) + "\n");
  }
  return 0;
}

int runClassify(int argc, char** argv) {
  std::vector<std::string> words(argv + 1, argv + argc);
  if (!words.empty() && (words[0] == "--help" || words[0] == "-h")) {
    std::cout << kClassifyUsage;
    return 0;
  }
  std::string image_path, model_path = learn::defaultClassifierPath();
  decompose::DecomposeParams params;
  try {
    for (size_t i = 0; i < words.size(); ++i) {
      if (words[i] == "--model" || words[i] == "--method") {
        if (i + 1 >= words.size()) throw std::invalid_argument(words[i] + " needs a value");
        if (words[i] == "--model") model_path = words[i + 1];
        if (words[i] == "--method") params.method = decompose::parseMethod(words[i + 1]);
        ++i;
      } else if (words[i].rfind("--", 0) == 0) {
        throw std::invalid_argument("unknown option '" + words[i] + "'");
      } else if (image_path.empty()) {
        image_path = words[i];
      } else {
        throw std::invalid_argument("one image at a time (got '" + words[i] + "' too)");
      }
    }
    if (image_path.empty()) throw std::invalid_argument("IMAGE is required");
  } catch (const std::exception& error) {
    std::cerr << "shufa classify: " << error.what() << "\n";
    return 2;
  }
  const auto classifier = learn::StrokeClassifier::load(model_path);
  const auto result = decompose::decompose(decompose::loadImage(image_path), params);
  const auto predictions = learn::classifyStrokes(result, classifier);
  nlohmann::json strokes = nlohmann::json::array();
  for (size_t i = 0; i < predictions.size(); ++i) {
    const auto& p = predictions[i];
    const auto label = core::paperClassOf(p.type);
    nlohmann::json top = nlohmann::json::array();
    for (size_t k = 0; k < std::min<size_t>(3, p.probabilities.size()); ++k) {
      top.push_back(
          {{"type", p.probabilities[k].first}, {"probability", p.probabilities[k].second}});
    }
    strokes.push_back({{"index", i},
                       {"type", p.type},
                       {"label", label ? nlohmann::json(*label) : nlohmann::json()},
                       {"confidence", p.confidence},
                       {"top", top}});
  }
  std::printf("%s\n",
              nlohmann::json({{"input", image_path}, {"model", model_path}, {"strokes", strokes}})
                  .dump(2)
                  .c_str());
  return 0;
}

}  // namespace shufa::cli
