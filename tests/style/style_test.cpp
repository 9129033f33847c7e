// Styles: the JSON form, bad files, strokes by type (own, double names, composed), and the
// two shipped styles.
#include "style/style.hpp"

#include "core/vocabulary.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace shufa::style {
namespace {

namespace fs = std::filesystem;

StyleStroke straight(cv::Point2d end, int points = 15) {
  StyleStroke s;
  for (int i = 0; i < points; ++i) s.points.push_back(end * (i / double(points - 1)));
  return s;
}

Style fivePrimitives() {
  Style s;
  s.name = "five";
  s.strokes["horizontal"] = straight({0.4, 0});
  s.strokes["vertical"] = straight({0, 0.5});
  s.strokes["left-falling"] = straight({-0.2, 0.3});
  s.strokes["right-falling"] = straight({0.3, 0.3});
  s.strokes["point"] = straight({0.05, 0.05});
  return s;
}

fs::path temporary(const std::string& name) {
  return fs::temp_directory_path() / (name + std::to_string(::getpid()) + ".json");
}

TEST(Style, FileRoundTrip) {
  Style s = fivePrimitives();
  s.description = "test";
  s.strokes["横"] = straight({0.3, -0.02});
  s.strokes["横"].width = std::vector<double>(15, 0.04);
  s.strokes["横"].source = "hand";
  const fs::path path = temporary("style");
  writeStyle(s, path.string());
  const Style back = readStyle(path.string());
  fs::remove(path);
  EXPECT_EQ(back.name, "five");
  EXPECT_EQ(back.description, "test");
  ASSERT_EQ(back.strokes.size(), 6u);
  const StyleStroke& h = back.strokes.at("横");
  ASSERT_EQ(h.points.size(), 15u);
  EXPECT_NEAR(h.points.back().x, 0.3, 1e-5);
  EXPECT_NEAR(h.points.back().y, -0.02, 1e-5);
  EXPECT_EQ(h.width.size(), 15u);
  EXPECT_EQ(h.source, "hand");
}

TEST(Style, BadFilesNameTheFileAndTheProblem) {
  const fs::path path = temporary("bad-style");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{", "not JSON"},
      {R"({"strokes": {}})", "name"},
      {R"({"name": "a b", "strokes": {}})", "name 'a b'"},
      {R"({"name": "x"})", "strokes"},
      {R"({"name": "x", "units": "mm", "strokes": {}})", "units"},
      {R"({"name": "x", "strokes": {"横": {"points": [[0, 0]]}}})", "at least 2"},
      {R"({"name": "x", "strokes": {"横": {"points": [[0.1, 0], [1, 0]]}}})", "start at"},
      {R"({"name": "x", "strokes": {"横": {"points": [[0, 0], [1]]}}})", "[x, y]"},
      {R"({"name": "x", "strokes": {"横": {"points": [[0, 0], [99, 0]]}}})", "beyond"},
      {R"({"name": "x", "strokes": {"横": {"points": [[0, 0], [1, 0]], "width": [0.1]}}})",
       "1 widths for 2 points"},
  };
  for (const auto& [text, expected] : cases) {
    std::ofstream(path) << text;
    try {
      readStyle(path.string());
      ADD_FAILURE() << "accepted " << text;
    } catch (const StyleError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(path.string()), std::string::npos) << message;
      EXPECT_NE(message.find(expected), std::string::npos) << message;
    }
  }
  fs::remove(path);
  EXPECT_THROW(readStyle("/no/such/style.json"), StyleError);
}

TEST(Style, StrokeForFindsOwnDoubleNamesAndPrimitives) {
  Style s = fivePrimitives();
  s.strokes["横撇|横钩"] = straight({0.3, 0.3});
  EXPECT_NEAR(strokeFor(s, "横撇|横钩")->points.back().x, 0.3, 1e-9);
  EXPECT_NEAR(strokeFor(s, "横钩")->points.back().y, 0.3, 1e-9);  // a half of the double name
  EXPECT_NEAR(strokeFor(s, "横")->points.back().x, 0.4, 1e-9);    // its five-class primitive
  EXPECT_NEAR(strokeFor(s, "点2")->points.back().x, 0.05, 1e-9);  // cnchar's second dot
  EXPECT_FALSE(strokeFor(s, "no such type").has_value());
  // A five-class name finds the cnchar primitive a style stores.
  Style cnchar;
  cnchar.strokes["横"] = straight({0.45, -0.01});
  EXPECT_NEAR(strokeFor(cnchar, "horizontal")->points.back().x, 0.45, 1e-9);
}

TEST(Style, FoldedStrokesComposeFromPrimitives) {
  const Style s = fivePrimitives();
  // 横折 = 横 then 竖: from (0, 0) along to (0.4, 0), then down to (0.4, 0.5).
  const auto fold = strokeFor(s, "横折");
  ASSERT_TRUE(fold.has_value());
  ASSERT_EQ(fold->points.size(), 15u);
  EXPECT_NEAR(fold->points.front().x, 0, 1e-9);
  EXPECT_NEAR(fold->points.back().x, 0.4, 1e-6);
  EXPECT_NEAR(fold->points.back().y, 0.5, 1e-6);
  // Equidistant along the whole fold (0.9 long): 14 steps of 0.9 / 14, the corner among them.
  const double step = 0.9 / 14;
  EXPECT_NEAR(cv::norm(fold->points[1] - fold->points[0]), step, 1e-6);
  EXPECT_NEAR(fold->points[6].y, 0, 1e-6);
  EXPECT_GT(fold->points[7].y, 0);
  // 竖钩 ends in the built-in hook flick, up and to the left of the vertical's end.
  const auto hook = strokeFor(s, "竖钩");
  ASSERT_TRUE(hook.has_value());
  EXPECT_LT(hook->points.back().x, 0);
  EXPECT_LT(hook->points.back().y, 0.5);
}

TEST(Style, EveryCncharTypeCanBeLabelledAndWrittenFromTheFivePrimitives) {
  const Style s = fivePrimitives();
  const auto& known = knownTypes();
  for (const auto& type : core::strokeTypes()) {
    EXPECT_NE(std::find(known.begin(), known.end(), type), known.end()) << type;
    const auto stroke = strokeFor(s, type);
    ASSERT_TRUE(stroke.has_value()) << type;
    EXPECT_EQ(stroke->points.size(), 15u) << type;
  }
}

TEST(Style, StrokeFromPathScalesAndStartsAtZero) {
  std::vector<cv::Point2d> path;
  for (int i = 0; i <= 100; ++i) path.push_back({200.0 + 2 * i, 50.0});
  const StyleStroke s = strokeFromPath(path, 400, "test");
  ASSERT_EQ(s.points.size(), 15u);
  EXPECT_EQ(s.points.front(), cv::Point2d(0, 0));
  EXPECT_NEAR(s.points.back().x, 0.5, 1e-9);  // 200 units of a 400-unit character
  EXPECT_THROW(strokeFromPath({{0, 0}}, 1, "one point"), StyleError);
  EXPECT_THROW(strokeFromPath(path, 0, "no extent"), StyleError);
}

TEST(Style, NamesAreChecked) {
  EXPECT_TRUE(isValidStyleName("kai-mean"));
  EXPECT_TRUE(isValidStyleName("my_style2"));
  EXPECT_FALSE(isValidStyleName(""));
  EXPECT_FALSE(isValidStyleName("../etc"));
  EXPECT_FALSE(isValidStyleName("a b"));
  EXPECT_FALSE(isValidStyleName(std::string(65, 'a')));
}

const Style& shipped(const std::string& name) {
  static const Style mean = readStyle(builtinStylesDir() + "/kai-mean.json");
  static const Style bold = readStyle(builtinStylesDir() + "/kai-bold.json");
  return name == "kai-mean" ? mean : bold;
}

TEST(ShippedStyles, MeanKaiHasEveryCorpusTypeRunningTheRightWay) {
  const Style& s = shipped("kai-mean");
  EXPECT_EQ(s.strokes.size(), 26u);  // every cnchar name of the top 3,500
  auto end = [&](const std::string& type) { return s.strokes.at(type).points.back(); };
  // Kai horizontals run right and rise a little; verticals run down; 撇 down-left; 捺 down-right.
  EXPECT_GT(end("横").x, 0.2);
  EXPECT_LT(end("横").y, 0);
  EXPECT_GT(end("横").x, 5 * std::abs(end("横").y));
  EXPECT_GT(end("竖").y, 0.2);
  EXPECT_LT(std::abs(end("竖").x), 0.2 * end("竖").y);
  EXPECT_LT(end("撇").x, -0.1);
  EXPECT_GT(end("撇").y, 0.1);
  EXPECT_GT(end("捺").x, 0.1);
  EXPECT_GT(end("捺").y, 0.1);
  EXPECT_LT(cv::norm(end("点")), cv::norm(end("横")) / 2);  // dots are short
  for (const auto& [type, stroke] : s.strokes) {
    ASSERT_EQ(stroke.width.size(), 15u) << type;
    for (double w : stroke.width) EXPECT_LT(w, 0.15) << type;
  }
}

TEST(ShippedStyles, BoldIsVisiblyDifferentFromMean) {
  const Style& mean = shipped("kai-mean");
  const Style& bold = shipped("kai-bold");
  ASSERT_EQ(bold.strokes.size(), mean.strokes.size());
  double shift = 0, width_ratio = 0;
  int n = 0;
  for (const auto& [type, stroke] : mean.strokes) {
    const StyleStroke& other = bold.strokes.at(type);
    for (size_t i = 1; i < stroke.points.size(); ++i, ++n) {
      shift += cv::norm(stroke.points[i] - other.points[i]);
      width_ratio += other.width[i] / std::max(1e-6, stroke.width[i]);
    }
  }
  EXPECT_GT(shift / n, 0.03);       // points move by 3% of a character on average
  EXPECT_GT(width_ratio / n, 1.4);  // and the pen is broader
}

}  // namespace
}  // namespace shufa::style
