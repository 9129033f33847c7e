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

TEST(DecomposeBridges, ElbowCornerStaysUnbridged) {
  const DecompositionResult result = bridged(withRects({{20, 30, 120, 12}, {128, 30, 12, 110}}));
  EXPECT_EQ(result.cross_corners.size(), 1u);
  EXPECT_TRUE(result.links.empty());
  EXPECT_EQ(result.strokes.size(), 1u);
}

TEST(DecomposeBridges, BridgesNeverCrossPaper) {
  // Two bars side by side with a gap: their facing corners are close but paper lies between.
  const DecompositionResult result =
      bridged(withRects({{20, 40, 50, 12}, {20, 52, 12, 60}, {76, 40, 50, 12}, {114, 52, 12, 60}}));
  EXPECT_TRUE(result.links.empty());
  EXPECT_EQ(result.strokes.size(), 2u);
}

TEST(DecomposeBridges, MethodNamesRoundTrip) {
  EXPECT_EQ(parseMethod(methodName(Method::kPaper)), Method::kPaper);
  EXPECT_EQ(parseMethod(methodName(Method::kBridges)), Method::kBridges);
  EXPECT_THROW(parseMethod("magic"), DecomposeError);
  EXPECT_EQ(DecomposeParams{}.method, Method::kBridges);
}

}  // namespace
}  // namespace shufa::decompose
