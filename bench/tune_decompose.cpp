// Grid search of decomposition parameters on the corpus (tuning set only: Jun Da ranks
// 1-3,500, outlines of the gkai00mp-derived data). Prints F1 / mean IoU / exact per setting.
// usage: shufa-tune-decompose [--top N] [--threads N] name=v1,v2,... [name=...]
// (any DecomposeParams field by name, decompose/params.hpp)
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "corpus/corpus.hpp"
#include "decompose/params.hpp"
#include "eval/decompose_bench.hpp"

using shufa::decompose::DecomposeParams;

int main(int argc, char** argv) {
  try {
    int top = 3500, threads = 2;
    std::vector<std::pair<std::string, std::vector<std::string>>> grid;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--top" && i + 1 < argc) {
        top = std::stoi(argv[++i]);
      } else if (arg == "--threads" && i + 1 < argc) {
        threads = std::stoi(argv[++i]);
      } else if (const auto eq = arg.find('='); eq != std::string::npos) {
        std::vector<std::string> values;
        std::stringstream list(arg.substr(eq + 1));
        for (std::string v; std::getline(list, v, ',');) values.push_back(v);
        grid.emplace_back(arg.substr(0, eq), values);
      } else {
        throw std::invalid_argument("unexpected argument " + arg);
      }
    }
    if (top > 3500) throw std::invalid_argument("tuning is restricted to Jun Da ranks 1-3500");
    shufa::corpus::Corpus corpus(shufa::corpus::defaultSources());
    const auto characters = corpus.topCharacters(top);
    std::map<std::string, shufa::corpus::GroundTruth> truth;
    for (const auto& c : characters) truth.emplace(c, corpus.render(c, 160));
    shufa::eval::DecomposeBenchStages stages;
    stages.render = [&](const std::string& c) { return truth.at(c); };
    stages.decompose = [](const cv::Mat& image, const DecomposeParams& params) {
      return shufa::decompose::decompose(image, params);
    };
    // Every combination of the grid, odometer style.
    std::vector<size_t> at(grid.size(), 0);
    while (true) {
      shufa::eval::DecomposeBenchOptions options;
      options.top_n = top;
      options.threads = threads;
      options.inputs = {"outline"};
      std::string label;
      for (size_t g = 0; g < grid.size(); ++g) {
        shufa::decompose::setParam(options.params, grid[g].first, grid[g].second[at[g]]);
        label += grid[g].first + "=" + grid[g].second[at[g]] + " ";
      }
      const auto report = shufa::eval::runDecomposeBench(characters, stages, options);
      const auto& overall = report["inputs"]["outline"]["overall"];
      std::cout << label << "F1 " << overall["f1"] << " meanIoU " << overall["mean_iou"]
                << " exact " << overall["exact_rate"] << " count " << overall["count_exact_rate"]
                << std::endl;
      size_t g = 0;
      for (; g < grid.size(); ++g) {
        if (++at[g] < grid[g].second.size()) break;
        at[g] = 0;
      }
      if (g == grid.size()) break;
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "shufa-tune-decompose: " << e.what() << "\n";
    return 1;
  }
}
