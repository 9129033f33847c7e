// The `shufa decompose` contract, run on the real binary.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli/cli_run.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using shufa::test::CliRun;
using shufa::test::shufa;

class DecomposeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("shufa_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A plus sign, 300 x 200, off-centre: input pixels differ from the working frame.
  fs::path writePlus(const std::string& name) {
    cv::Mat image(200, 300, CV_8UC3, cv::Scalar(250, 250, 250));
    cv::rectangle(image, cv::Rect(120, 90, 140, 14), cv::Scalar(10, 10, 10), cv::FILLED);
    cv::rectangle(image, cv::Rect(183, 30, 14, 140), cv::Scalar(10, 10, 10), cv::FILLED);
    const fs::path path = dir_ / name;
    cv::imwrite(path.string(), image);
    return path;
  }

  fs::path writeBytes(const std::string& name, const std::string& bytes) {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
  }

  void expectCleanFailure(const CliRun& run) {
    EXPECT_NE(run.exit_code, 0);
    EXPECT_NE(run.exit_code, -1) << "crashed: " << run.error;
    ASSERT_FALSE(run.error.empty());
    // One line on stderr.
    EXPECT_EQ(run.error.find('\n'), run.error.size() - 1) << run.error;
  }

  fs::path dir_;
};

TEST_F(DecomposeCli, WritesTheResultContract) {
  const fs::path out = dir_ / "out";
  for (const char* format : {"plus.png", "plus.jpg", "plus.bmp", "plus.tiff"}) {
    SCOPED_TRACE(format);
    const CliRun run = shufa("decompose " + writePlus(format).string() + " --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.error;
    std::ifstream in(out / "result.json");
    const json result = json::parse(in);
    EXPECT_EQ(result["input"]["width"], 300);
    EXPECT_EQ(result["input"]["height"], 200);
    ASSERT_EQ(result["strokes"].size(), 2u);
    for (size_t i = 0; i < result["strokes"].size(); ++i) {
      const json& stroke = result["strokes"][i];
      EXPECT_EQ(stroke["index"], i);
      EXPECT_EQ(stroke["points"].size(), 15u);
      EXPECT_GE(stroke["skeleton"].size(), 2u);
      ASSERT_EQ(stroke["width"].size(), stroke["skeleton"].size());
      // Both bars are 14 px thick; a quarter along, the skeleton is on plain bar (the
      // middle is the crossing).
      EXPECT_NEAR(stroke["width"][stroke["width"].size() / 4].get<double>(), 14, 2);
      // The plus is 十: a 横 and a 竖, named by the default classifier.
      const bool horizontal =
          stroke["points"][14][0].get<double>() - stroke["points"][0][0].get<double>() > 100;
      EXPECT_EQ(stroke["type"], horizontal ? "横" : "竖");
      EXPECT_EQ(stroke["label"], horizontal ? "horizontal" : "vertical");
      EXPECT_GT(stroke["confidence"].get<double>(), 0.5);
      EXPECT_LE(stroke["confidence"].get<double>(), 1);
      const cv::Mat mask =
          cv::imread((out / stroke["mask"].get<std::string>()).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(mask.empty());
      EXPECT_EQ(mask.size(), cv::Size(300, 200));
      // All coordinates are input pixels and lie on the stroke's own mask (or next to it).
      for (const json& p : stroke["points"]) {
        const cv::Point q(static_cast<int>(p[0].get<double>() + 0.5),
                          static_cast<int>(p[1].get<double>() + 0.5));
        ASSERT_TRUE(cv::Rect(0, 0, 300, 200).contains(q));
        cv::Mat near = mask(cv::Rect(q.x - 2, q.y - 2, 5, 5) & cv::Rect(0, 0, 300, 200));
        EXPECT_GT(cv::countNonZero(near), 0) << q;
      }
    }
    // The two masks overlap at the crossing, and together cover the ink.
    const cv::Mat a = cv::imread((out / "stroke_000.png").string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat b = cv::imread((out / "stroke_001.png").string(), cv::IMREAD_GRAYSCALE);
    cv::Mat both;
    cv::bitwise_and(a, b, both);
    EXPECT_GT(cv::countNonZero(both), 100);
    EXPECT_FALSE(cv::imread((out / "overlay.png").string()).empty());
    EXPECT_EQ(result["stages"]["cross_corners"].size(), 4u);
  }
}

TEST_F(DecomposeCli, ReportsHowBlurredThePhotoWas) {
  for (const double sigma_px : {0.0, 2.0}) {
    SCOPED_TRACE(sigma_px);
    const fs::path path = writePlus("plus.png"), out = dir_ / "out";
    if (sigma_px > 0) {
      cv::Mat image = cv::imread(path.string());
      cv::GaussianBlur(image, image, cv::Size(), sigma_px, sigma_px);
      cv::imwrite(path.string(), image);
    }
    const CliRun run = shufa("decompose " + path.string() + " --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.error;
    std::ifstream in(out / "result.json");
    const json result = json::parse(in);
    EXPECT_NEAR(result["page"]["edge_blur"].get<double>(), sigma_px, 0.5);
    EXPECT_EQ(result["strokes"].size(), 2u);
  }
}

// A photo of a 田字格 practice sheet turned 4 degrees anticlockwise: the grid's turn is
// reported, clockwise positive, and the plus inside it still splits in two.
TEST_F(DecomposeCli, ReportsHowFarTheGridIsTurned) {
  for (const double degrees : {0.0, 4.0}) {
    SCOPED_TRACE(degrees);
    cv::Mat sheet(480, 480, CV_8UC3, cv::Scalar(245, 245, 245));
    const cv::Scalar grey(95, 95, 95);
    cv::rectangle(sheet, cv::Rect(40, 40, 400, 400), grey, 3);
    for (int at = 50; at < 430; at += 24) {  // dashed centre lines
      cv::line(sheet, {at, 240}, {at + 12, 240}, grey, 2);
      cv::line(sheet, {240, at}, {240, at + 12}, grey, 2);
    }
    cv::rectangle(sheet, cv::Rect(110, 200, 260, 26), cv::Scalar(15, 15, 15), cv::FILLED);
    cv::rectangle(sheet, cv::Rect(252, 90, 26, 290), cv::Scalar(15, 15, 15), cv::FILLED);
    const cv::Mat turn = cv::getRotationMatrix2D(cv::Point2f(240, 240), degrees, 1.0);
    cv::Mat photo;
    cv::warpAffine(sheet, photo, turn, sheet.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                   cv::Scalar::all(245));
    const fs::path path = dir_ / "sheet.png", out = dir_ / "out";
    cv::imwrite(path.string(), photo);
    const CliRun run = shufa("decompose " + path.string() + " --out " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.error;
    std::ifstream in(out / "result.json");
    const json result = json::parse(in);
    EXPECT_GT(result["page"]["grid_lines_removed"].get<int>(), 0);
    EXPECT_NEAR(result["page"]["grid_turn_deg"].get<double>(), -degrees, 0.7);
    EXPECT_EQ(result["strokes"].size(), 2u);
  }
}

TEST_F(DecomposeCli, BothMethodsRunAndSayWhichRan) {
  for (const char* method : {"bridges", "paper"}) {
    SCOPED_TRACE(method);
    const fs::path out = dir_ / method;
    const CliRun run = shufa("decompose " + writePlus("plus.png").string() + " --out " +
                             out.string() + " --method " + method);
    ASSERT_EQ(run.exit_code, 0) << run.error;
    std::ifstream in(out / "result.json");
    const json result = json::parse(in);
    EXPECT_EQ(result["method"], method);
    EXPECT_EQ(result["strokes"].size(), 2u);
  }
}

// Two plus signs side by side: two characters, reading order, each with its own masks.
TEST_F(DecomposeCli, EveryCharacterOfAPage) {
  cv::Mat image(200, 420, CV_8UC3, cv::Scalar(250, 250, 250));
  for (int x0 : {20, 230}) {
    cv::rectangle(image, cv::Rect(x0, 90, 170, 16), cv::Scalar(10, 10, 10), cv::FILLED);
    cv::rectangle(image, cv::Rect(x0 + 77, 20, 16, 160), cv::Scalar(10, 10, 10), cv::FILLED);
  }
  const fs::path path = dir_ / "two.png", out = dir_ / "out";
  cv::imwrite(path.string(), image);
  const CliRun run = shufa("decompose " + path.string() + " --out " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.error;
  std::ifstream in(out / "result.json");
  const json result = json::parse(in);
  ASSERT_EQ(result["characters"].size(), 2u);
  EXPECT_EQ(result["strokes"], result["characters"][0]["strokes"]);
  for (size_t c = 0; c < 2; ++c) {
    const json& character = result["characters"][c];
    SCOPED_TRACE(c);
    EXPECT_NEAR(character["box"][0].get<int>(), c == 0 ? 20 : 230, 2);
    ASSERT_EQ(character["strokes"].size(), 2u);
    for (const json& stroke : character["strokes"]) {
      const cv::Mat mask =
          cv::imread((out / stroke["mask"].get<std::string>()).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_EQ(mask.size(), image.size());
      const cv::Rect box = cv::boundingRect(mask);
      EXPECT_GE(box.x, c == 0 ? 15 : 225);
      EXPECT_LE(box.x + box.width, c == 0 ? 195 : 405);
    }
    // Horizontal before the vertical that crosses it, each written from its start.
    const json& first = character["strokes"][0]["points"];
    EXPECT_LT(first[0][0].get<double>(), first[14][0].get<double>());
    const json& second = character["strokes"][1]["points"];
    EXPECT_LT(second[0][1].get<double>(), second[14][1].get<double>());
  }
}

TEST_F(DecomposeCli, OrderByRuleOrModelFile) {
  const fs::path out = dir_ / "out", plus = writePlus("plus.png");
  CliRun run = shufa("decompose " + plus.string() + " --out " + out.string() + " --order reading");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  std::ifstream in(out / "result.json");
  EXPECT_EQ(json::parse(in)["order"], "reading");
  expectCleanFailure(
      shufa("decompose " + plus.string() + " --out " + out.string() + " --order sideways"));
  run = shufa("decompose " + plus.string() + " --out " + out.string() + " --order-model " +
              (dir_ / "no-such-model.yml.gz").string());
  expectCleanFailure(run);
  EXPECT_NE(run.error.find("no-such-model"), std::string::npos) << run.error;
}

TEST_F(DecomposeCli, ParametersAreSetByNameAndRecorded) {
  const fs::path plus = writePlus("plus.png");
  const auto read = [](const fs::path& dir) {
    std::ifstream in(dir / "result.json");
    return nlohmann::json::parse(in);
  };
  const fs::path plain = dir_ / "plain", tuned = dir_ / "tuned";
  ASSERT_EQ(shufa("decompose " + plus.string() + " --out " + plain.string()).exit_code, 0);
  EXPECT_EQ(read(plain)["params"], nlohmann::json::object());
  // A margin of 40 px changes the working frame, so the strokes move within it.
  const CliRun run = shufa("decompose " + plus.string() + " --out " + tuned.string() +
                           " --param margin_px=40 --param rejoin_crossed=0");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_EQ(read(tuned)["params"], (nlohmann::json{{"margin_px", 40}, {"rejoin_crossed", false}}));
  EXPECT_NE(read(tuned)["stages"], read(plain)["stages"]);
  expectCleanFailure(
      shufa("decompose " + plus.string() + " --out " + tuned.string() + " --param no_such_knob=1"));
  expectCleanFailure(
      shufa("decompose " + plus.string() + " --out " + tuned.string() + " --param margin_px=x"));
  const CliRun help = shufa("decompose --help");
  EXPECT_NE(help.output.find("harris_k=0.04"), std::string::npos) << help.output;
  EXPECT_NE(help.output.find("direction_thickness_ratio=1.43"), std::string::npos) << help.output;
}

TEST_F(DecomposeCli, BadInputsFailWithOneLine) {
  const fs::path out = dir_ / "out";
  expectCleanFailure(
      shufa("decompose " + writeBytes("empty.png", "").string() + " --out " + out.string()));
  expectCleanFailure(shufa("decompose " + writeBytes("text.png", "hello, not an image").string() +
                           " --out " + out.string()));
  expectCleanFailure(
      shufa("decompose " + (dir_ / "missing.png").string() + " --out " + out.string()));
  expectCleanFailure(shufa("decompose " + dir_.string() + " --out " + out.string()));
  // Truncated PNG.
  std::vector<unsigned char> png;
  cv::imencode(".png", cv::imread(writePlus("full.png").string()), png);
  expectCleanFailure(
      shufa("decompose " +
            writeBytes("cut.png", std::string(png.begin(), png.begin() + png.size() / 3)).string() +
            " --out " + out.string()));
  // A blank page.
  const fs::path blank = dir_ / "blank.png";
  cv::imwrite(blank.string(), cv::Mat(120, 120, CV_8UC1, cv::Scalar(255)));
  const CliRun blank_run = shufa("decompose " + blank.string() + " --out " + out.string());
  expectCleanFailure(blank_run);
  EXPECT_NE(blank_run.error.find("blank"), std::string::npos) << blank_run.error;
  // Over 50 megapixels (8000 x 7000 = 56 MP; a black-and-white PNG of that size is small).
  const fs::path huge = dir_ / "huge.png";
  cv::imwrite(huge.string(), cv::Mat(7000, 8000, CV_8UC1, cv::Scalar(255)));
  const CliRun huge_run = shufa("decompose " + huge.string() + " --out " + out.string());
  expectCleanFailure(huge_run);
  EXPECT_NE(huge_run.error.find("megapixels"), std::string::npos) << huge_run.error;
  // Usage errors.
  expectCleanFailure(shufa("decompose"));
  expectCleanFailure(shufa("decompose " + writePlus("p.png").string()));
  expectCleanFailure(shufa("decompose " + writePlus("q.png").string() + " --out " + out.string() +
                           " --method nonsense"));
  expectCleanFailure(shufa("frobnicate"));
  EXPECT_FALSE(fs::exists(out / "result.json"));
}

}  // namespace
