// shufa model convert: rewrite a learned model in another of its file forms (the binary form
// the build ships, or the text form training exports).
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "learn/classify.hpp"
#include "order/order.hpp"

namespace shufa::cli {
namespace {

constexpr const char* kUsage =
    "usage: shufa model convert order|classifier IN --out OUT\n"
    "  Reads the model IN (either form) and writes it to OUT: the binary form when OUT ends\n"
    "  in .bin, else the text form (an order model as OpenCV YAML, which a binary-read model\n"
    "  cannot give; a classifier as shufa's libsvm text).\n";

}  // namespace

int runModel(int argc, char** argv) {
  std::vector<std::string> words;
  std::string out;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    }
    if (arg == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (arg.rfind("--", 0) == 0) {
      std::cerr << "shufa model: unknown option " << arg << "\n";
      return 2;
    } else {
      words.push_back(arg);
    }
  }
  if (words.size() != 3 || words[0] != "convert" || out.empty() ||
      (words[1] != "order" && words[1] != "classifier")) {
    std::cerr << "shufa model: expected 'convert order|classifier IN --out OUT'\n";
    return 2;
  }
  if (words[1] == "order") {
    order::StrokeOrderModel::load(words[2]).save(out);
  } else {
    learn::StrokeClassifier::load(words[2]).save(out);
  }
  return 0;
}

}  // namespace shufa::cli
