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

class GoldenCharacter : public ::testing::TestWithParam<const char*> {};

// Characters within the paper's reach (few crossings; T joins with a corner on each side).
TEST_P(GoldenCharacter, EveryStrokeFoundAsInTheGroundTruth) {
  const corpus::GroundTruth truth = sharedCorpus().render(GetParam(), 160);
  for (const cv::Mat* input : {&truth.outline_image, &truth.font_image}) {
    SCOPED_TRACE(input == &truth.outline_image ? "outline" : "font");
    const auto result = decompose::decompose(*input);
    const eval::CharacterScore score =
        eval::scoreCharacter(strokeMasks(result), truth.stroke_masks);
    EXPECT_EQ(score.predicted_strokes, score.truth_strokes);
    EXPECT_EQ(score.matched, score.truth_strokes);
    EXPECT_GT(score.iou_sum / score.truth_strokes, 0.75);
  }
}

INSTANTIATE_TEST_SUITE_P(PaperDomain, GoldenCharacter,
                         ::testing::Values("十", "人", "王", "二", "三", "上", "小", "八", "工",
                                           "干", "土", "丁", "又", "千", "川", "山"));

// Beyond the paper's reach strokes may be merged, but no ink is lost and none invented.
TEST(GoldenCharacterCoverage, MasksCoverTheInkOfHardCharacters) {
  for (const char* character : {"大", "木", "永", "中", "国", "我", "爱", "書", "龍"}) {
    SCOPED_TRACE(character);
    const corpus::GroundTruth truth = sharedCorpus().render(character, 160);
    if (truth.stroke_masks.empty()) continue;
    const auto result = decompose::decompose(truth.outline_image);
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

}  // namespace
}  // namespace shufa
