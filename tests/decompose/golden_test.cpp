// The paper's method on real characters of the corpus, checked against ground truth.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <numeric>

#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "eval/eval.hpp"

namespace shufa {
namespace {

const corpus::Corpus& sharedCorpus() {
  static const corpus::Corpus instance(corpus::defaultSources());
  return instance;
}

std::vector<cv::Mat> strokeMasks(const decompose::DecompositionResult& result) {
  std::vector<cv::Mat> masks;
  for (const auto& s : result.strokes) masks.push_back(s.mask_input);
  return masks;
}

struct GoldenCase {
  decompose::Method method;
  const char* character;
};

void PrintTo(const GoldenCase& c, std::ostream* out) {
  *out << decompose::methodName(c.method) << " " << c.character;
}

class GoldenCharacter : public ::testing::TestWithParam<GoldenCase> {};

TEST_P(GoldenCharacter, EveryStrokeFoundAsInTheGroundTruth) {
  const corpus::GroundTruth truth = sharedCorpus().render(GetParam().character, 160);
  decompose::DecomposeParams params;
  params.method = GetParam().method;
  for (const cv::Mat* input : {&truth.outline_image, &truth.font_image}) {
    SCOPED_TRACE(input == &truth.outline_image ? "outline" : "font");
    const auto result = decompose::decompose(*input, params);
    const eval::CharacterScore score =
        eval::scoreCharacter(strokeMasks(result), truth.stroke_masks);
    EXPECT_EQ(score.predicted_strokes, score.truth_strokes);
    EXPECT_EQ(score.matched, score.truth_strokes);
    EXPECT_GT(score.iou_sum / score.truth_strokes, 0.75);
  }
}

std::vector<GoldenCase> cases(decompose::Method method, std::vector<const char*> characters) {
  std::vector<GoldenCase> all;
  for (const char* c : characters) all.push_back({method, c});
  return all;
}

// The paper's method: characters within its reach (few crossings, T joins).
INSTANTIATE_TEST_SUITE_P(Paper, GoldenCharacter,
                         ::testing::ValuesIn(cases(decompose::Method::kPaper,
                                                   {"十", "人", "王", "二", "三", "上", "小", "八",
                                                    "工", "干", "土", "丁", "又", "千", "川",
                                                    "山"})));

// The bridge method also splits three-stroke junctions, meeting points and many crossings,
// Y junctions where one stroke ends and another begins on a third (永 冰), and strokes that
// leave another where a third crosses it (木 相 本), the closing 横 of an enclosure meeting
// a leaning 竖 (日 目 自), a stroke's head cut out where another starts on it (实), and a
// folded 撇点 on a hole that stays whole (女 如).
INSTANTIATE_TEST_SUITE_P(Bridges, GoldenCharacter,
                         ::testing::ValuesIn(cases(decompose::Method::kBridges,
                                                   {"十", "人", "王", "二", "三", "上", "下", "小",
                                                    "八", "入", "工", "干", "土", "丁", "七", "力",
                                                    "又", "千", "大", "川", "国", "火", "永", "冰",
                                                    "泳", "木", "相", "本", "日", "目", "自", "实",
                                                    "女", "如", "口", "田", "回"})));

// Beyond the paper's reach strokes may be merged, but no ink is lost and none invented.
TEST(GoldenCharacterCoverage, MasksCoverTheInkOfHardCharacters) {
  for (const char* character : {"大", "木", "永", "中", "国", "我", "爱", "書", "龍"}) {
    SCOPED_TRACE(character);
    const corpus::GroundTruth truth = sharedCorpus().render(character, 160);
    if (truth.stroke_masks.empty()) continue;
    for (const auto method : {decompose::Method::kPaper, decompose::Method::kBridges}) {
      decompose::DecomposeParams params;
      params.method = method;
      const auto result = decompose::decompose(truth.outline_image, params);
      cv::Mat covered = cv::Mat::zeros(truth.outline_image.size(), CV_8UC1);
      for (const auto& s : result.strokes) cv::bitwise_or(covered, s.mask_input, covered);
      cv::Mat ink = truth.outline_image < 128, missed, invented;
      cv::bitwise_and(ink, ~covered, missed);
      cv::bitwise_and(~ink, covered, invented);
      EXPECT_LT(cv::countNonZero(missed), 0.03 * cv::countNonZero(ink));
      EXPECT_EQ(cv::countNonZero(invented), 0);
      for (const auto& s : result.strokes) {
        EXPECT_EQ(s.points_input.size(), 15u);
        EXPECT_EQ(s.representation.size(), 15u);
      }
    }
  }
}

}  // namespace
}  // namespace shufa
