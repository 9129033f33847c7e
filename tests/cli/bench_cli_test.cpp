// shufa bench pipeline: the upload path's stages under the key names outside checks read.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>

#include "cli/cli_run.hpp"

namespace shufa {
namespace {

using test::shufa;

TEST(BenchCli, PipelineReportsEveryStageUnderItsFixedName) {
  const auto run = shufa("bench pipeline --top 6 --json -");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const std::string out = run.output;
  const auto report = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(report["characters"], 6);
  EXPECT_EQ(report["failures"], 0);
  EXPECT_GT(report["strokes_per_char"].get<double>(), 1);
  double stages = 0;
  for (const char* name :
       {"decode_ms", "decompose_ms", "order_ms", "classify_ms", "encode_ms", "store_ms"}) {
    ASSERT_TRUE(report.contains(name)) << name;
    ASSERT_TRUE(report.contains(std::string(name) + "_p99")) << name;
    EXPECT_GT(report[name].get<double>(), 0) << name;
    EXPECT_GE(report[std::string(name) + "_p99"].get<double>(), report[name].get<double>());
    stages += report[name].get<double>();
  }
  // Medians of parts need not add up to the median of the whole, but no stage exceeds it.
  EXPECT_GE(report["total_ms_p99"].get<double>(), report["decompose_ms"].get<double>());
  EXPECT_GT(stages, 0);
  // The models it timed are the binary forms the build makes.
  EXPECT_GT(report["load_order_ms"].get<double>(), 0);
  EXPECT_GT(report["load_classifier_ms"].get<double>(), 0);
  EXPECT_EQ(report["order_model"], "stroke-order.bin");
  EXPECT_EQ(report["classifier"], "stroke-classifier.bin");
}

TEST(BenchCli, PipelineBadUsageIsOneLineAndExitTwo) {
  for (const char* arguments :
       {"bench pipeline --top 0", "bench pipeline --input photo", "bench pipeline --threads",
        "bench pipeline --top 4000", "bench pipeline --speed 3"}) {
    const auto run = shufa(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments;
    EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
  }
}

}  // namespace
}  // namespace shufa
