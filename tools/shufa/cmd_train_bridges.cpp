// shufa train bridges: learn the bridge check from the ground-truth strokes of the most
// frequent characters and write it as the C++ source the engine compiles in.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "args.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"
#include "eval/bridge_data.hpp"

namespace shufa::cli {
namespace {

constexpr const char* kUsage =
    "usage: shufa train bridges --out FILE [--top N] [--trees N] [--depth N] [--min-samples N]\n"
    "                           [--threads N]\n"
    "  --out FILE         C++ source to write (engine/decompose/bridge_trees_data.inc)\n"
    "  --top N            train on the N most frequent characters (default 3500, at most\n"
    "                     3500: rarer characters are kept for independent evaluation)\n"
    "  --trees N          regression trees per fold (default 20); --depth N (default 8);\n"
    "  --min-samples N    a node with fewer examples is not split (default 40)\n"
    "  --threads N        characters examined at once (default 2)\n";

/// Held-out figures: each example judged by the fold that never saw its character.
nlohmann::json heldOutReport(const std::vector<decompose::BridgeExample>& examples,
                             const decompose::TreeEnsemble& trees, double min_probability) {
  long correct = 0, kept = 0, positives = 0, vetoed_positives = 0;
  for (const auto& example : examples) {
    const bool pass = trees.predict(example.features.data(), example.fold) >= min_probability;
    correct += pass == (example.label == 1);
    kept += pass;
    positives += example.label == 1;
    vetoed_positives += example.label == 1 && !pass;
  }
  const double n = std::max<double>(1, static_cast<double>(examples.size()));
  return {{"examples", examples.size()},
          {"separating", positives},
          {"min_probability", min_probability},
          {"held_out_accuracy", correct / n},
          {"kept", kept / n},
          {"separating_vetoed", vetoed_positives / std::max<double>(1, positives)}};
}

}  // namespace

int runTrainBridges(const std::vector<std::string>& words) {
  std::string out;
  int top_n = 3500, threads = 2;
  decompose::BridgeTrainParams params;
  try {
    for (size_t i = 1; i < words.size(); i += 2) {
      const std::string& option = words[i];
      if (option == "--help" || option == "-h") {
        std::cout << kUsage;
        return 0;
      }
      if (i + 1 >= words.size()) throw std::invalid_argument(option + " needs a value");
      const std::string& value = words[i + 1];
      if (option == "--out") {
        out = value;
      } else if (option == "--top") {
        top_n = requirePositiveInt(option, value);
      } else if (option == "--trees") {
        params.trees = requirePositiveInt(option, value);
      } else if (option == "--depth") {
        params.max_depth = requirePositiveInt(option, value);
      } else if (option == "--min-samples") {
        params.min_samples = requirePositiveInt(option, value);
      } else if (option == "--threads") {
        threads = requirePositiveInt(option, value);
      } else {
        throw std::invalid_argument("unknown option '" + option + "'");
      }
    }
    if (out.empty()) throw std::invalid_argument("--out FILE is required");
    requireTuningTop(top_n);
  } catch (const std::invalid_argument& error) {
    std::cerr << "shufa train: " << error.what() << "\n";
    return 2;
  }
  const corpus::Corpus corpus(corpus::defaultSources());
  const decompose::DecomposeParams decompose_params;
  const auto examples =
      eval::bridgeExamples(corpus, top_n, params.folds, threads, decompose_params);
  std::fprintf(stderr, "training on %zu candidate bridges of %d characters, %d folds\n",
               examples.size(), top_n, params.folds);
  decompose::TreeEnsemble trees;
  try {
    trees = decompose::trainBridgeTrees(examples, params);
  } catch (const std::invalid_argument& error) {
    std::cerr << "shufa train: " << error.what() << "\n";
    return 1;
  }
  std::ofstream file(out);
  file << decompose::ensembleSource(trees, "Bridge check: ranks 1-" + std::to_string(top_n) + ", " +
                                               std::to_string(params.trees) + " trees x " +
                                               std::to_string(params.folds) + " folds, depth " +
                                               std::to_string(params.max_depth) + ", min samples " +
                                               std::to_string(params.min_samples) + ".");
  if (!file) {
    std::cerr << "shufa train: cannot write " << out << "\n";
    return 1;
  }
  std::printf("%s\n",
              heldOutReport(examples, trees, decompose_params.bridges.bridge_min_probability)
                  .dump(2)
                  .c_str());
  return 0;
}

}  // namespace shufa::cli
