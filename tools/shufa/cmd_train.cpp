// shufa train order: learn the stroke-order model from the corpus order of the most
// frequent characters, report its held-out figures and write the model file.
#include <cstdio>
#include <iostream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"
#include "eval/order_data.hpp"

namespace shufa::cli {
namespace {

constexpr const char* kUsage =
    "usage: shufa train order --out FILE [--top N] [--folds K] [--trees N] [--depth N]\n"
    "       shufa train classifier --out FILE [options]  (shufa train classifier --help)\n"
    "       shufa train bridges --out FILE [options]     (shufa train bridges --help)\n"
    "  --out FILE   model file (.yml or .yml.gz)\n"
    "  --top N      train on the N most frequent characters (default 3500, at most 3500:\n"
    "               rarer characters are kept for independent evaluation)\n"
    "  --folds K    models split by character, for held-out figures (default 5)\n"
    "  --trees N    boosted trees per model (default 100); --depth N their depth (default 6)\n"
    "  --examples truth|decomposed|both\n"
    "               learn from the ground-truth strokes, from the strokes of every exactly\n"
    "               decomposed outline and font rendering, or from both (default both)\n"
    "  --threads N  fold models trained at once (default 1)\n";

}  // namespace

int runTrain(int argc, char** argv) {
  std::vector<std::string> words(argv + 1, argv + argc);
  if (!words.empty() && (words[0] == "--help" || words[0] == "-h")) {
    std::cout << kUsage;
    return 0;
  }
  if (!words.empty() && words[0] == "classifier") return runTrainClassifier(words);
  if (!words.empty() && words[0] == "bridges") return runTrainBridges(words);
  std::string out;
  std::string examples_from = "both";
  int top_n = 3500;
  order::OrderTrainParams params;
  try {
    if (words.empty() || words[0] != "order") {
      throw std::invalid_argument(
          "what to train? 'order', 'classifier' or 'bridges' (try 'shufa train --help')");
    }
    for (size_t i = 1; i < words.size(); i += 2) {
      const std::string& option = words[i];
      if (i + 1 >= words.size()) throw std::invalid_argument(option + " needs a value");
      const std::string& value = words[i + 1];
      if (option == "--out") {
        out = value;
      } else if (option == "--top") {
        top_n = requirePositiveInt(option, value);
      } else if (option == "--folds") {
        params.folds = requirePositiveInt(option, value);
      } else if (option == "--trees") {
        params.trees = requirePositiveInt(option, value);
      } else if (option == "--depth") {
        params.tree_depth = requirePositiveInt(option, value);
      } else if (option == "--threads") {
        params.threads = requirePositiveInt(option, value);
      } else if (option == "--examples") {
        if (value != "truth" && value != "decomposed" && value != "both") {
          throw std::invalid_argument("--examples is truth, decomposed or both, not '" + value +
                                      "'");
        }
        examples_from = value;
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
  const auto truth = eval::orderExamples(corpus, top_n, 160, 2);
  std::vector<order::OrderExample> examples;
  if (examples_from != "decomposed") examples = truth;
  if (examples_from != "truth") {
    auto decomposed = eval::decomposedOrderExamples(corpus, top_n, 160, 2);
    examples.insert(examples.end(), std::make_move_iterator(decomposed.begin()),
                    std::make_move_iterator(decomposed.end()));
  }
  std::fprintf(stderr, "training on %zu examples (%s), %d folds\n", examples.size(),
               examples_from.c_str(), params.folds);
  const auto model = order::StrokeOrderModel::train(examples, params);
  model.save(out);
  // Held out on the ground-truth strokes whatever the model learnt from.
  std::printf("%s\n", eval::heldOutOrderReport(truth, model).dump(2).c_str());
  return 0;
}

}  // namespace shufa::cli
