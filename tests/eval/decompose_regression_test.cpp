// Holds each method's accuracy on the most frequent characters at or above what
// docs/benchmarks.md reports (accuracy only; timings are never asserted).
#include <gtest/gtest.h>

#include "corpus/corpus.hpp"
#include "eval/decompose_bench.hpp"
#include "order/order.hpp"

namespace shufa::eval {
namespace {

struct Floor {
  const char* input;
  double f1, mean_iou, exact_rate;
  double order_exact_rate = 0, mean_kendall_tau = -1;
};

void expectFloors(decompose::Method method, int top_n, const std::vector<Floor>& floors) {
  const corpus::Corpus corpus(corpus::defaultSources());
  const order::StrokeOrderModel model = order::StrokeOrderModel::load(order::defaultModelPath());
  DecomposeBenchOptions options;
  options.top_n = top_n;
  options.threads = 2;
  options.method = decompose::methodName(method);
  options.params.method = method;
  options.order_model = &model;  // each character by the fold model that never saw it
  options.inputs.clear();
  for (const Floor& floor : floors) options.inputs.push_back(floor.input);
  const nlohmann::json report = runDecomposeBench(corpus, options);
  ASSERT_EQ(report["characters_scored"], top_n);
  for (const Floor& floor : floors) {
    SCOPED_TRACE(floor.input);
    const auto& overall = report["inputs"][floor.input]["overall"];
    EXPECT_GE(overall["f1"].get<double>(), floor.f1);
    EXPECT_GE(overall["mean_iou"].get<double>(), floor.mean_iou);
    EXPECT_GE(overall["exact_rate"].get<double>(), floor.exact_rate);
    EXPECT_GE(overall["order_exact_rate"].get<double>(), floor.order_exact_rate);
    EXPECT_GE(overall["mean_kendall_tau"].get<double>(), floor.mean_kendall_tau);
    EXPECT_EQ(report["inputs"][floor.input]["failures"], 0);
  }
}

// Each floor is the figure last measured (docs/benchmarks.md), less a margin of about
// 0.01-0.02. Paper method (2026-12-24), F1 / mean IoU / exact / order exact / Kendall tau:
// top 500 outline 0.705, 0.541, 0.174, 0.148, 0.907; font 0.682, 0.499, 0.156, 0.136, 0.900. Bridge method, F1 / mean IoU / exact:
// top 500 outline 0.985, 0.935, 0.880; font 0.987, 0.901, 0.908; top 200 page 0.984, 0.940,
// 0.885; combined 0.986, 0.902, 0.885. Order exact / Kendall tau (2026-12-21): top 500
// outline 0.796, 0.973; font 0.826, 0.974; top 200 page 0.825, 0.971; combined 0.815, 0.977.
TEST(DecomposeRegression, PaperMethodTop500HoldsItsFloor) {
  expectFloors(decompose::Method::kPaper, 500,
               {{"outline", 0.69, 0.53, 0.16, 0.13, 0.88}, {"font", 0.67, 0.49, 0.14, 0.12, 0.88}});
}

TEST(DecomposeRegression, BridgeMethodTop500HoldsItsFloor) {
  expectFloors(
      decompose::Method::kBridges, 500,
      {{"outline", 0.975, 0.92, 0.865, 0.78, 0.96}, {"font", 0.975, 0.89, 0.89, 0.81, 0.96}});
}

TEST(DecomposeRegression, BridgeMethodOnDegradedPagesTop200HoldsItsFloor) {
  expectFloors(
      decompose::Method::kBridges, 200,
      {{"page", 0.972, 0.925, 0.87, 0.805, 0.955}, {"combined", 0.975, 0.885, 0.86, 0.80, 0.96}});
}

}  // namespace
}  // namespace shufa::eval
