// Holds the paper method's accuracy on the 500 most frequent characters at or above what
// docs/benchmarks.md reports (accuracy only; timings are never asserted).
#include <gtest/gtest.h>

#include "corpus/corpus.hpp"
#include "eval/decompose_bench.hpp"

namespace shufa::eval {
namespace {

struct Floor {
  const char* input;
  double f1, mean_iou, exact_rate;
};

void expectFloors(decompose::Method method, const std::vector<Floor>& floors) {
  const corpus::Corpus corpus(corpus::defaultSources());
  DecomposeBenchOptions options;
  options.top_n = 500;
  options.threads = 2;
  options.method = decompose::methodName(method);
  options.params.method = method;
  const nlohmann::json report = runDecomposeBench(corpus, options);
  ASSERT_EQ(report["characters_scored"], 500);
  for (const Floor& floor : floors) {
    SCOPED_TRACE(floor.input);
    const auto& overall = report["inputs"][floor.input]["overall"];
    EXPECT_GE(overall["f1"].get<double>(), floor.f1);
    EXPECT_GE(overall["mean_iou"].get<double>(), floor.mean_iou);
    EXPECT_GE(overall["exact_rate"].get<double>(), floor.exact_rate);
    EXPECT_EQ(report["inputs"][floor.input]["failures"], 0);
  }
}

// Measured 2026-12-14 (docs/benchmarks.md, top 500), less a margin of about 0.01.
TEST(DecomposeRegression, PaperMethodTop500HoldsItsFloor) {
  expectFloors(decompose::Method::kPaper,
               {{"outline", 0.69, 0.53, 0.16}, {"font", 0.67, 0.49, 0.14}});
}

TEST(DecomposeRegression, BridgeMethodTop500HoldsItsFloor) {
  expectFloors(decompose::Method::kBridges,
               {{"outline", 0.92, 0.83, 0.52}, {"font", 0.92, 0.80, 0.54}});
}

}  // namespace
}  // namespace shufa::eval
