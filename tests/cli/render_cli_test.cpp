// shufa render: frames of the arm writing and the flat ink, from an image or a G-code job.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>

#include "cli/cli_run.hpp"

namespace shufa::test {
namespace {

namespace fs = std::filesystem;

const std::string kYong = std::string(SHUFA_SOURCE_DIR) + "/assets/samples/yong.png";

class RenderCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("shufa-render-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  int frames() const {
    int count = 0;
    for (const auto& entry : fs::directory_iterator(dir_))
      count += entry.path().filename().string().rfind("frame_", 0) == 0;
    return count;
  }
  fs::path dir_;
};

TEST_F(RenderCli, ImageGivesFramesAndInkInTheInputFrame) {
  const CliRun run =
      shufa("render " + kYong + " --out " + dir_.string() + " --fps 2 --size 320x240");
  ASSERT_EQ(run.exit_code, 0) << run.output << run.error;
  // "6.982 s of writing at 2 fps": a frame every half second from the start, and the end.
  double seconds = 0;
  ASSERT_EQ(std::sscanf(run.output.c_str() + run.output.find('('), "(%lf s", &seconds), 1)
      << run.output;
  EXPECT_EQ(frames(), static_cast<int>(std::ceil(seconds * 2 - 1e-6)) + 1);
  const cv::Mat first = cv::imread((dir_ / "frame_0000.png").string());
  EXPECT_EQ(first.size(), cv::Size(320, 240));
  const cv::Mat input = cv::imread(kYong, cv::IMREAD_GRAYSCALE);
  const cv::Mat ink = cv::imread((dir_ / "ink.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(ink.size(), input.size());
  const double both = cv::countNonZero((ink < 128) & (input < 128));
  const double either = cv::countNonZero((ink < 128) | (input < 128));
  EXPECT_GT(both / either, 0.3);
}

TEST_F(RenderCli, GcodeJobGivesTheBoardAroundItsInk) {
  fs::create_directories(dir_);
  const std::string job = (dir_ / "yong.gcode").string();
  ASSERT_EQ(shufa("write " + kYong + " --gcode " + job).exit_code, 0);
  const CliRun run = shufa("render " + job + " --out " + (dir_ / "out").string() + " --fps 0");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const cv::Mat ink = cv::imread((dir_ / "out" / "ink.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(ink.empty());
  // 永 fills most of a 64 mm box: at 4 px/mm with 5 mm margins, about 300 px a side.
  EXPECT_GT(ink.cols, 200);
  EXPECT_GT(ink.rows, 200);
  EXPECT_GT(cv::countNonZero(ink < 128), 0.05 * ink.total());
  EXPECT_FALSE(fs::exists(dir_ / "out" / "frame_0000.png"));  // --fps 0
}

TEST_F(RenderCli, WithoutEglTheInkIsWrittenAndTheErrorNamesEgl) {
  const CliRun run = shufa("render " + kYong + " --out " + dir_.string() + " --fps 1",
                           "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.error.find("EGL"), std::string::npos) << run.error;
  EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
  EXPECT_TRUE(fs::exists(dir_ / "ink.png"));
}

TEST_F(RenderCli, BadUsageIsOneLineAndExitTwo) {
  for (const std::string& args :
       {std::string("render"), "render " + kYong, "render " + kYong + " --out x --fps -1",
        "render " + kYong + " --out x --size 10x10", "render " + kYong + " --out x --camera 1,2",
        "render " + kYong + " --out x --bogus"}) {
    const CliRun run = shufa(args);
    EXPECT_EQ(run.exit_code, 2) << args;
    EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << args << run.error;
  }
  const CliRun missing = shufa("render /nonexistent.png --out " + dir_.string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(std::count(missing.error.begin(), missing.error.end(), '\n'), 1) << missing.error;
}

}  // namespace
}  // namespace shufa::test
