// rejoinCrossedStrokes on drawn pieces whose strokes are known by construction.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"
#include "eval/eval.hpp"

namespace shufa::decompose {
namespace {

constexpr int kWidthPx = 11;

cv::Mat line(cv::Point from, cv::Point to) {
  cv::Mat mask = cv::Mat::zeros(160, 160, CV_8U);
  cv::line(mask, from, to, cv::Scalar(255), kWidthPx);
  return mask;
}

cv::Mat box(cv::Rect r) {
  cv::Mat mask = cv::Mat::zeros(160, 160, CV_8U);
  cv::rectangle(mask, r, cv::Scalar(255), cv::FILLED);
  return mask;
}

StrokePiece piece(const cv::Mat& mask) { return {largestOutline(mask), mask}; }

cv::Mat inkOf(const std::vector<StrokePiece>& pieces) {
  cv::Mat ink = cv::Mat::zeros(160, 160, CV_8U);
  for (const auto& p : pieces) ink |= p.mask;
  return ink;
}

double bestIoU(const std::vector<StrokePiece>& pieces, const cv::Mat& expected) {
  double best = 0;
  for (const auto& p : pieces) best = std::max(best, eval::maskIoU(p.mask, expected));
  return best;
}

// A 横 across the middle, rows 75-85: the crossing stroke of every case.
const cv::Mat kCrossing = box({20, 75, 121, 11});

TEST(RejoinCrossedStrokes, JoinsAVerticalTheCrossingCutInTwo) {
  // 十 as the walk can leave it: the 横 whole, its 竖 in two pieces above and below it.
  std::vector<StrokePiece> pieces = {piece(kCrossing), piece(box({75, 20, 11, 55})),
                                     piece(box({75, 86, 11, 55}))};
  const cv::Mat ink = inkOf(pieces);
  rejoinCrossedStrokes(pieces, ink, kWidthPx, DecomposeParams{});
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_GT(bestIoU(pieces, box({75, 20, 11, 121})), 0.95) << "the 竖 runs through the crossing";
  EXPECT_GT(bestIoU(pieces, kCrossing), 0.99) << "the 横 keeps its crossing";
  for (const auto& p : pieces) {
    EXPECT_EQ(cv::countNonZero(p.mask & ~ink), 0) << "a joined piece holds paper";
    EXPECT_FALSE(p.outline.empty());
  }
}

TEST(RejoinCrossedStrokes, JoinsAStrokesHeadAboveTheCrossing) {
  // 女's 撇: a short head above the 横 and the stroke going on below it.
  const cv::Mat head = box({76, 66, 9, 9}), rest = line({80, 90}, {70, 140});
  std::vector<StrokePiece> pieces = {piece(kCrossing), piece(head), piece(rest)};
  rejoinCrossedStrokes(pieces, inkOf(pieces), kWidthPx, DecomposeParams{});
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_GT(bestIoU(pieces, kCrossing), 0.99);
  EXPECT_GT(bestIoU(pieces, head | rest), 0.85) << "the head joins the 撇, not the 横";
}

TEST(RejoinCrossedStrokes, SplitsWhatTheJoinShowsToBranch) {
  // 禾: below the 横 the 竖 and the 撇 leave the crossing as one piece (a λ, whose skeleton
  // does not branch); joined to the 竖 above, it branches and splits.
  const cv::Mat upright = box({75, 20, 11, 121}), sweep = line({80, 91}, {30, 135});
  std::vector<StrokePiece> pieces = {piece(kCrossing), piece(box({75, 20, 11, 55})),
                                     piece(box({75, 86, 11, 55}) | sweep)};
  rejoinCrossedStrokes(pieces, inkOf(pieces), kWidthPx, DecomposeParams{});
  ASSERT_EQ(pieces.size(), 3u);
  EXPECT_GT(bestIoU(pieces, upright), 0.85);
  EXPECT_GT(bestIoU(pieces, sweep), 0.75);
  EXPECT_GT(bestIoU(pieces, kCrossing), 0.99);
}

TEST(RejoinCrossedStrokes, LeavesPiecesThatAreNotInLine) {
  const DecomposeParams params;
  // Sideways by two widths, as the two 竖 of 卄 would stand.
  std::vector<StrokePiece> offset = {piece(kCrossing), piece(box({60, 20, 11, 55})),
                                     piece(box({90, 86, 11, 55}))};
  rejoinCrossedStrokes(offset, inkOf(offset), kWidthPx, params);
  EXPECT_EQ(offset.size(), 3u);
  // A 撇 leaving the crossing under a 竖 that stops at the 横 (the turn is 45 degrees).
  std::vector<StrokePiece> turning = {piece(kCrossing), piece(box({75, 20, 11, 55})),
                                      piece(line({80, 86}, {130, 136}))};
  rejoinCrossedStrokes(turning, inkOf(turning), kWidthPx, params);
  EXPECT_EQ(turning.size(), 3u);
}

TEST(RejoinCrossedStrokes, NeedsAStrokeBetweenThePieces) {
  // In line, but the gap between them is paper: two strokes, as the two 竖 of 丨丨 stacked.
  std::vector<StrokePiece> pieces = {piece(box({20, 140, 40, 11})), piece(box({75, 20, 11, 55})),
                                     piece(box({75, 86, 11, 40}))};
  rejoinCrossedStrokes(pieces, inkOf(pieces), kWidthPx, DecomposeParams{});
  EXPECT_EQ(pieces.size(), 3u);
}

TEST(RejoinCrossedStrokes, NoStrokeWidthLeavesThePieces) {
  std::vector<StrokePiece> pieces = {piece(kCrossing), piece(box({75, 20, 11, 55})),
                                     piece(box({75, 86, 11, 55}))};
  rejoinCrossedStrokes(pieces, inkOf(pieces), 0, DecomposeParams{});
  EXPECT_EQ(pieces.size(), 3u);
  DecomposeParams no_reach;
  no_reach.bridges.rejoin_max_gap_widths = 0.5;  // the pieces stand 12 px apart at their contacts
  rejoinCrossedStrokes(pieces, inkOf(pieces), kWidthPx, no_reach);
  EXPECT_EQ(pieces.size(), 3u);
}

}  // namespace
}  // namespace shufa::decompose
