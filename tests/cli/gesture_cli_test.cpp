// `shufa gesture import` and `shufa style`, on the real binary and real files.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "cli/cli_run.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using shufa::test::shufa;

const std::string kData = std::string(SHUFA_SOURCE_DIR) + "/tests/data/gesture/";

class GestureCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("shufa_gesture_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  json style(const std::string& name) {
    std::ifstream in(dir_ / (name + ".json"));
    return json::parse(in);
  }
  fs::path dir_;
};

TEST_F(GestureCli, PenRecordingBecomesANewStylesStroke) {
  const auto run = shufa("gesture import " + kData + "pen_stroke.json --style mine --type 横" +
                         " --styles-dir " + dir_.string());
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const json s = style("mine");
  EXPECT_EQ(s["name"], "mine");
  ASSERT_EQ(s["strokes"].size(), 1u);
  const json& points = s["strokes"]["横"]["points"];
  ASSERT_EQ(points.size(), 15u);
  EXPECT_EQ(points[0], json::array({0.0, 0.0}));
  // The pen moved right (and a little down on screen) between its down and up events.
  EXPECT_GT(points[14][0].get<double>(), 0);
  EXPECT_GT(points[14][0].get<double>(), 3 * std::abs(points[14][1].get<double>()));
  // A second import adds to the same file.
  ASSERT_EQ(shufa("gesture import " + kData + "points.csv --style mine --type 点 --styles-dir " +
                  dir_.string())
                .exit_code,
            0);
  EXPECT_EQ(style("mine")["strokes"].size(), 2u);
}

TEST_F(GestureCli, ImportIntoABuiltInStyleStartsFromItsCopy) {
  const auto run = shufa("gesture import " + kData + "msrc12_right_arm.csv --style kai-mean" +
                         " --type horizontal --styles-dir " + dir_.string());
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const json s = style("kai-mean");
  EXPECT_EQ(s["strokes"].size(), 27u);  // the 26 corpus types and the new primitive
  EXPECT_NE(s["strokes"]["horizontal"]["source"].get<std::string>().find("msrc12"),
            std::string::npos);
}

TEST_F(GestureCli, BadInputIsOneLineAndLeavesNoFile) {
  fs::create_directories(dir_);
  const fs::path broken = dir_ / "broken.csv";
  std::ofstream(broken) << "0 1 2 3\n";
  const auto run = shufa("gesture import " + broken.string() + " --style mine --type 横" +
                         " --styles-dir " + dir_.string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.error.find("broken.csv"), std::string::npos) << run.error;
  EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
  EXPECT_FALSE(fs::exists(dir_ / "mine.json"));
  EXPECT_EQ(shufa("gesture import " + kData + "points.csv --style mine --type 不是").exit_code, 2);
  EXPECT_EQ(shufa("gesture import " + kData + "points.csv --style ../x --type 横").exit_code, 2);
  EXPECT_EQ(shufa("gesture import " + kData + "points.csv --type 横").exit_code, 2);
}

TEST_F(GestureCli, StyleShowListsTheShippedTypes) {
  const auto run = shufa("style show kai-bold");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_NE(run.output.find("横折钩"), std::string::npos);
  EXPECT_NE(run.output.find("derived from kai-mean"), std::string::npos);
  EXPECT_EQ(shufa("style show no-such-style").exit_code, 1);
}

}  // namespace
