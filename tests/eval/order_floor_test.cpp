// The order model alone on ground-truth strokes of the top 3,500, each character ordered by
// the fold model that never saw it (eval::heldOutOrderReport; docs/benchmarks.md, "Stroke
// order on the ground-truth strokes"). The floors sit just below the figures measured at
// HEAD (3,500 characters): order exact 0.8626, Kendall tau 0.9838, pair accuracy 0.9919, 13+
// strokes 0.7143; the reading rule 0.0477.
#include <gtest/gtest.h>

#include "eval/order_data.hpp"

namespace shufa::eval {
namespace {

TEST(OrderFloor, HeldOutOrderOfGroundTruthStrokesTop3500) {
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto examples = orderExamples(corpus, 3500, 160, 2);
  ASSERT_GE(examples.size(), 3499u);
  const auto model = order::StrokeOrderModel::load(order::defaultModelPath());
  const nlohmann::json report = heldOutOrderReport(examples, model);
  SCOPED_TRACE(report.dump());
  EXPECT_EQ(report["characters"].get<int>(), static_cast<int>(examples.size()));
  EXPECT_GE(report["order_exact_rate"].get<double>(), 0.855);
  EXPECT_GE(report["mean_kendall_tau"].get<double>(), 0.980);
  EXPECT_GE(report["pair_accuracy"].get<double>(), 0.990);
  // The model must beat the rule it replaces by far; the rule itself is a fixed baseline.
  EXPECT_LT(report["reading_rule"]["order_exact_rate"].get<double>(), 0.10);
  EXPECT_GE(report["by_stroke_count"]["13+"]["order_exact_rate"].get<double>(), 0.70);
}

}  // namespace
}  // namespace shufa::eval
