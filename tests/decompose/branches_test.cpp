// splitBranches on drawn shapes whose strokes are known by construction.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "decompose/steps.hpp"
#include "eval/eval.hpp"

namespace shufa::decompose {
namespace {

struct Segment {
  cv::Point from, to;
};

cv::Mat drawn(const std::vector<Segment>& segments, int thickness_px = 11) {
  cv::Mat mask = cv::Mat::zeros(160, 160, CV_8U);
  for (const auto& s : segments) cv::line(mask, s.from, s.to, cv::Scalar(255), thickness_px);
  return mask;
}

// For each drawn segment, the best IoU any split mask reaches with it.
std::vector<double> bestIoUs(const std::vector<cv::Mat>& parts,
                             const std::vector<Segment>& segments) {
  std::vector<double> best;
  for (const auto& s : segments) {
    double b = 0;
    for (const auto& part : parts) b = std::max(b, eval::maskIoU(part, drawn({s})));
    best.push_back(b);
  }
  return best;
}

void expectCoversInkOnly(const cv::Mat& ink, const std::vector<cv::Mat>& parts) {
  cv::Mat covered = cv::Mat::zeros(ink.size(), CV_8U);
  for (const auto& part : parts) {
    EXPECT_EQ(cv::countNonZero(part & ~ink), 0) << "a part holds pixels that are not ink";
    covered |= part;
  }
  EXPECT_EQ(cv::countNonZero(ink & ~covered), 0) << "ink left out of every part";
}

TEST(SplitBranches, StraightBarWithBluntEndsStaysWhole) {
  const cv::Mat bar = drawn({{{30, 80}, {130, 80}}}, 15);
  EXPECT_EQ(splitBranches(bar, DecomposeParams{}).size(), 1u);
}

TEST(SplitBranches, FoldStaysWhole) {
  // 横折: along, then down; one stroke turning, not two.
  const cv::Mat fold = drawn({{{30, 40}, {120, 40}}, {{120, 40}, {115, 130}}});
  EXPECT_EQ(splitBranches(fold, DecomposeParams{}).size(), 1u);
}

TEST(SplitBranches, PlusSplitsIntoItsTwoBars) {
  const std::vector<Segment> bars = {{{20, 80}, {140, 80}}, {{80, 20}, {80, 140}}};
  const cv::Mat plus = drawn(bars);
  const auto parts = splitBranches(plus, DecomposeParams{});
  ASSERT_EQ(parts.size(), 2u);
  for (double iou : bestIoUs(parts, bars)) EXPECT_GT(iou, 0.85);
  expectCoversInkOnly(plus, parts);
}

TEST(SplitBranches, BranchesLeavingABarAtOnePointSplitOff) {
  // 木 without its 竖: the 撇 and the 捺 leave the 横 where it is crossed.
  const std::vector<Segment> strokes = {
      {{20, 50}, {140, 50}}, {{80, 50}, {30, 130}}, {{80, 50}, {135, 125}}};
  const cv::Mat ink = drawn(strokes);
  const auto parts = splitBranches(ink, DecomposeParams{});
  ASSERT_EQ(parts.size(), 3u);
  for (double iou : bestIoUs(parts, strokes)) EXPECT_GT(iou, 0.75);
  expectCoversInkOnly(ink, parts);
}

TEST(SplitBranches, TeeGivesBarAndStem) {
  const std::vector<Segment> strokes = {{{20, 40}, {140, 40}}, {{80, 40}, {80, 140}}};
  const cv::Mat tee = drawn(strokes);
  const auto parts = splitBranches(tee, DecomposeParams{});
  ASSERT_EQ(parts.size(), 2u);
  for (double iou : bestIoUs(parts, strokes)) EXPECT_GT(iou, 0.8);
}

TEST(SplitBranches, EmptyMaskComesBackAsIs) {
  const cv::Mat empty = cv::Mat::zeros(40, 40, CV_8U);
  const auto parts = splitBranches(empty, DecomposeParams{});
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(cv::countNonZero(parts[0]), 0);
}

}  // namespace
}  // namespace shufa::decompose
