// The bridge method's steps on shapes whose answer is known by construction.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "decompose/shapes.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

using namespace test_shapes;

DecompositionResult bridged(const cv::Mat& image) {
  return decompose(image, paramsFor(Method::kBridges));
}

TEST(DecomposeBridges, ConvexShapesHaveNoConcaveCorner) {
  cv::Mat binary = cv::Mat::zeros(160, 160, CV_8UC1);
  cv::rectangle(binary, cv::Rect(40, 40, 80, 30), cv::Scalar(255), cv::FILLED);
  cv::circle(binary, {80, 120}, 25, cv::Scalar(255), cv::FILLED);
  EXPECT_TRUE(findConcaveCorners(extractContours(binary), DecomposeParams{}).empty());
}

TEST(DecomposeBridges, PlusGetsFourCornersBridgedIntoTwoBars) {
  const cv::Rect bar(20, 74, 120, 12), post(74, 20, 12, 120);
  const DecompositionResult result = bridged(withRects({bar, post}));
  EXPECT_EQ(result.cross_corners.size(), 4u);
  // Each inner corner bridges to its two neighbours: the four sides of the crossing.
  EXPECT_EQ(result.links.size(), 4u);
  ASSERT_EQ(result.strokes.size(), 2u);
  EXPECT_GT(bestIoU(result, rectMask(bar)), 0.9);
  EXPECT_GT(bestIoU(result, rectMask(post)), 0.9);
}

TEST(DecomposeBridges, TeeGetsOneBridge) {
  const cv::Rect top(20, 30, 120, 12), stem(74, 42, 12, 100);
  const DecompositionResult result = bridged(withRects({top, stem}));
  EXPECT_EQ(result.cross_corners.size(), 2u);
  EXPECT_EQ(result.links.size(), 1u);
  ASSERT_EQ(result.strokes.size(), 2u);
  EXPECT_GT(bestIoU(result, rectMask(top)), 0.85);
  EXPECT_GT(bestIoU(result, rectMask(stem)), 0.85);
}

// 横折: arms left and down are one folded stroke.
TEST(DecomposeBridges, ElbowCornerStaysUnbridged) {
  const DecompositionResult result = bridged(withRects({{20, 30, 120, 12}, {128, 30, 12, 110}}));
  EXPECT_EQ(result.cross_corners.size(), 1u);
  EXPECT_TRUE(result.links.empty());
  EXPECT_EQ(result.strokes.size(), 1u);
}

TEST(DecomposeBridges, BridgesNeverCrossPaper) {
  // ┌ and ┐ side by side with a gap: their facing corners are close but paper lies
  // between. The ┌ is a join (cut on its own), the ┐ a fold.
  const DecompositionResult result =
      bridged(withRects({{20, 40, 50, 12}, {20, 52, 12, 60}, {76, 40, 50, 12}, {114, 52, 12, 60}}));
  for (const auto& link : result.links) EXPECT_EQ(link.rule, "join");
  EXPECT_EQ(result.links.size(), 1u);
  EXPECT_EQ(result.strokes.size(), 3u);
}

// Arms right and down (the top left of 口 or 厂): two strokes meet, cut across the corner.
TEST(DecomposeBridges, JoinCornerIsCutIntoTwoStrokes) {
  const cv::Rect bar(40, 30, 100, 12), post(40, 42, 12, 100);
  const DecompositionResult result = bridged(withRects({bar, post}));
  ASSERT_EQ(result.links.size(), 1u);
  EXPECT_EQ(result.links[0].rule, "join");
  ASSERT_EQ(result.strokes.size(), 2u);
  // The cut runs across the shorter arm: one stroke keeps the corner square.
  EXPECT_GT(std::max(bestIoU(result, rectMask(bar)), bestIoU(result, rectMask(post))), 0.85);
  EXPECT_GT(std::min(bestIoU(result, rectMask(bar | cv::Rect(40, 30, 12, 12))),
                     bestIoU(result, rectMask(post | cv::Rect(40, 30, 12, 12)))),
            0.8);
}

// A frame like 口: 竖, 横折 and the closing 横, as a calligrapher counts them.
TEST(DecomposeBridges, FrameSplitsLikeKou) {
  const cv::Rect left(30, 30, 12, 100), top(42, 30, 88, 12), right(118, 42, 12, 88),
      bottom(42, 118, 76, 12);
  const DecompositionResult result = bridged(withRects({left, top, right, bottom}));
  EXPECT_EQ(result.hole_count, 1);
  ASSERT_EQ(result.strokes.size(), 3u);
  EXPECT_GT(bestIoU(result, rectMask(left)), 0.8);
  cv::Mat fold = rectMask(top) | rectMask(right);
  EXPECT_GT(bestIoU(result, fold), 0.8);
  EXPECT_GT(bestIoU(result, rectMask(bottom)), 0.7);
}

TEST(DecomposeBridges, MethodNamesRoundTrip) {
  EXPECT_EQ(parseMethod(methodName(Method::kPaper)), Method::kPaper);
  EXPECT_EQ(parseMethod(methodName(Method::kBridges)), Method::kBridges);
  EXPECT_THROW(parseMethod("magic"), DecomposeError);
  EXPECT_EQ(DecomposeParams{}.method, Method::kBridges);
}

}  // namespace
}  // namespace shufa::decompose
