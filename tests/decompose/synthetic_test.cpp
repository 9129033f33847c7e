// Each step on synthetic shapes whose answer is known by construction.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "core/polyline.hpp"
#include "decompose/shapes.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

using namespace test_shapes;

const cv::Rect kBar(20, 74, 120, 12);   // horizontal
const cv::Rect kPost(74, 20, 12, 120);  // vertical

TEST(DecomposeContour, OuterIsClockwiseFromRightmostPoint) {
  cv::Mat binary = cv::Mat::zeros(40, 40, CV_8UC1);
  cv::rectangle(binary, cv::Rect(10, 10, 20, 10), cv::Scalar(255), cv::FILLED);
  const auto contours = extractContours(binary);
  ASSERT_EQ(contours.size(), 1u);
  const auto& points = contours[0].points;
  EXPECT_FALSE(contours[0].is_hole);
  // Rightmost, then topmost among the rightmost.
  EXPECT_EQ(points.front(), cv::Point(29, 10));
  // Clockwise on screen from the top-right corner goes down the right side.
  EXPECT_EQ(points[1], cv::Point(29, 11));
  // Eight-connected: consecutive points are neighbours.
  for (size_t i = 0; i < points.size(); ++i) {
    const cv::Point d = points[(i + 1) % points.size()] - points[i];
    EXPECT_LE(std::max(std::abs(d.x), std::abs(d.y)), 1);
  }
  EXPECT_EQ(points.size(), 2u * (20 + 10) - 4);
}

TEST(DecomposeContour, RingHasAHoleWithInkOnTheRight) {
  cv::Mat binary = cv::Mat::zeros(60, 60, CV_8UC1);
  cv::circle(binary, {30, 30}, 20, cv::Scalar(255), 6);
  const auto contours = extractContours(binary);
  ASSERT_EQ(contours.size(), 2u);
  int holes = 0;
  for (const auto& c : contours) {
    holes += c.is_hole;
    // Walking with ink on the right: one step right of the direction of travel is ink.
    const cv::Point a = c.points[0], b = c.points[3];
    const cv::Point2d dir = cv::Point2d(b - a) * (1.0 / cv::norm(b - a));
    const cv::Point right(static_cast<int>(std::lround(a.x - dir.y * 2)),
                          static_cast<int>(std::lround(a.y + dir.x * 2)));
    EXPECT_NE(binary.at<unsigned char>(right), 0) << "hole=" << c.is_hole;
  }
  EXPECT_EQ(holes, 1);
}

TEST(DecomposeCorners, SquareHasFourConvexCandidatesAndNoCrossCorner) {
  cv::Mat binary = cv::Mat::zeros(160, 160, CV_8UC1);
  cv::rectangle(binary, cv::Rect(40, 40, 80, 80), cv::Scalar(255), cv::FILLED);
  const DecomposeParams params;
  const auto contours = extractContours(binary);
  auto candidates = findCornerCandidates(contours, harrisResponse(binary, params), params);
  ASSERT_EQ(candidates.size(), 4u);
  for (const auto& c : candidates) {
    const bool near_corner =
        (std::abs(c.position.x - 40) <= 3 || std::abs(c.position.x - 119) <= 3) &&
        (std::abs(c.position.y - 40) <= 3 || std::abs(c.position.y - 119) <= 3);
    EXPECT_TRUE(near_corner) << c.position;
  }
  applyTangentTest(candidates, contours, binary, params);
  for (const auto& c : candidates) EXPECT_FALSE(c.is_cross_corner) << c.position;
}

TEST(DecomposeCorners, TangentsOfAConcaveCornerEndInsideTheInk) {
  const DecompositionResult result = decompose(withRects({kBar, kPost}), paperMethod());
  ASSERT_EQ(result.cross_corners.size(), 4u);
  for (const auto& c : result.candidates) {
    if (!c.is_cross_corner) continue;
    // The four inner corners of the plus lie within a few pixels of the crossing.
    const cv::Point2d p = result.transform.toInput(cv::Point2d(c.position.x, c.position.y));
    EXPECT_NEAR(p.x, 79.5, 9);
    EXPECT_NEAR(p.y, 79.5, 9);
  }
}

TEST(DecomposeStrokes, PlusSplitsIntoItsTwoBarsAsFig5) {
  const DecompositionResult result = decompose(withRects({kBar, kPost}), paperMethod());
  EXPECT_EQ(result.cross_corners.size(), 4u);
  ASSERT_EQ(result.strokes.size(), 2u);
  // Each bar is complete, crossing included (Fig. 6's gap is filled).
  EXPECT_GT(bestIoU(result, rectMask(kBar)), 0.9);
  EXPECT_GT(bestIoU(result, rectMask(kPost)), 0.9);
  int slope_links = 0;
  for (const auto& link : result.links) slope_links += link.rule == "slope";
  EXPECT_EQ(slope_links, 4);
}

TEST(DecomposeStrokes, TeeSplitsAtItsTwoCorners) {
  const cv::Rect top(20, 30, 120, 12), stem(74, 42, 12, 100);
  const DecompositionResult result = decompose(withRects({top, stem}), paperMethod());
  EXPECT_EQ(result.cross_corners.size(), 2u);
  ASSERT_EQ(result.strokes.size(), 2u);
  EXPECT_GT(bestIoU(result, rectMask(top)), 0.85);
  EXPECT_GT(bestIoU(result, rectMask(stem)), 0.85);
}

TEST(DecomposeStrokes, ElbowStaysOneStroke) {
  // A folded stroke: one concave corner, nothing to pair it with.
  const DecompositionResult result =
      decompose(withRects({{20, 30, 120, 12}, {128, 30, 12, 110}}), paperMethod());
  EXPECT_EQ(result.cross_corners.size(), 1u);
  EXPECT_TRUE(result.links.empty());
  EXPECT_EQ(result.strokes.size(), 1u);
}

TEST(DecomposeStrokes, RingIsOneStrokeWithOneHole) {
  cv::Mat image = paper();
  cv::circle(image, {80, 80}, 50, cv::Scalar(0), 12);
  const DecompositionResult result = decompose(image, paperMethod());
  EXPECT_EQ(result.hole_count, 1);
  ASSERT_EQ(result.strokes.size(), 1u);
  cv::Mat ink;
  cv::threshold(image, ink, 128, 255, cv::THRESH_BINARY_INV);
  EXPECT_GT(eval::maskIoU(result.strokes[0].mask_input, ink), 0.95);
}

TEST(DecomposeStrokes, SeparateComponentsAreSeparateStrokes) {
  const DecompositionResult result =
      decompose(withRects({{20, 30, 120, 12}, {20, 110, 120, 12}}), paperMethod());
  ASSERT_EQ(result.strokes.size(), 2u);
  // Traversal starts at the rightmost point: ties go to the top one.
  EXPECT_LT(result.strokes[0].skeleton_input.front().y, result.strokes[1].skeleton_input.front().y);
}

TEST(DecomposeFrame, WorkingFrameKeepsAspectAndMapsBack) {
  // A wide bar in a large, off-centre image.
  cv::Mat image(600, 900, CV_8UC1, cv::Scalar(255));
  cv::rectangle(image, cv::Rect(300, 200, 400, 50), cv::Scalar(0), cv::FILLED);
  const DecompositionResult result = decompose(image, paperMethod());
  EXPECT_EQ(result.binary_working.size(), cv::Size(160, 160));
  const cv::Rect ink = cv::boundingRect(result.binary_working);
  EXPECT_NEAR(ink.width, 144, 2);                // 160 minus two 8 px margins
  EXPECT_NEAR(ink.height, 144.0 * 50 / 400, 2);  // aspect kept
  // A working pixel maps onto the same ink in the input.
  const cv::Point2d left = result.transform.toInput(cv::Point2d(ink.x, ink.y + ink.height / 2));
  EXPECT_NEAR(left.x, 300, 3);
  EXPECT_NEAR(left.y, 225, 3);
  ASSERT_EQ(result.strokes.size(), 1u);
  EXPECT_EQ(result.strokes[0].mask_input.size(), image.size());
  EXPECT_GT(eval::maskIoU(result.strokes[0].mask_input,
                          [&] {
                            cv::Mat m = cv::Mat::zeros(image.size(), CV_8UC1);
                            cv::rectangle(m, cv::Rect(300, 200, 400, 50), cv::Scalar(255),
                                          cv::FILLED);
                            return m;
                          }()),
            0.97);
}

TEST(DecomposeSkeleton, HorizontalBarScansLeftToRightAlongItsMiddle) {
  const cv::Mat mask = rectMask({20, 70, 100, 11});
  const auto skeleton = scanSkeleton(mask, 1.0);
  ASSERT_EQ(skeleton.size(), 100u);
  EXPECT_DOUBLE_EQ(skeleton.front().x, 20);
  EXPECT_DOUBLE_EQ(skeleton.back().x, 119);
  for (const auto& p : skeleton) EXPECT_DOUBLE_EQ(p.y, 75);
}

TEST(DecomposeSkeleton, VerticalBarScansTopToBottom) {
  const auto skeleton = scanSkeleton(rectMask({60, 10, 10, 120}), 1.0);
  ASSERT_EQ(skeleton.size(), 120u);
  EXPECT_DOUBLE_EQ(skeleton.front().y, 10);
  EXPECT_DOUBLE_EQ(skeleton.back().y, 129);
  EXPECT_DOUBLE_EQ(skeleton.front().x, 64.5);
}

TEST(DecomposePoints, FifteenEquidistantPointsAndDeltas) {
  const std::vector<cv::Point2d> line{{0, 0}, {10, 0}, {28, 0}};
  const auto points = core::resampleEquidistant(line, 15);
  ASSERT_EQ(points.size(), 15u);
  for (int k = 0; k < 15; ++k) EXPECT_NEAR(points[k].x, 2.0 * k, 1e-9);
  const auto deltas = toDeltaRepresentation(points);
  EXPECT_EQ(deltas[0], cv::Point2d(0, 0));
  for (int k = 1; k < 15; ++k) EXPECT_NEAR(deltas[k].x, 2.0, 1e-9);
  // An L-shaped path: arc length, not straight-line distance.
  const auto corner = core::resampleEquidistant({{0, 0}, {10, 0}, {10, 10}}, 3);
  EXPECT_NEAR(corner[1].x, 10, 1e-9);
  EXPECT_NEAR(corner[1].y, 0, 1e-9);
  EXPECT_EQ(core::resampleEquidistant({{3, 4}}, 15).size(), 15u);
}

TEST(DecomposeInput, BlankAndBadImagesAreRefused) {
  EXPECT_THROW(decompose(paper(), paperMethod()), DecomposeError);
  EXPECT_THROW(decompose(paper()), DecomposeError);
  EXPECT_THROW(decompose(cv::Mat(50, 50, CV_8UC1, cv::Scalar(0)), paperMethod()), DecomposeError);
  EXPECT_THROW(decodeImage({}), DecomposeError);
  EXPECT_THROW(decodeImage({'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'a', 'g', 'e'}),
               DecomposeError);
}

TEST(DecomposeInput, OversizedPngIsRefusedFromItsHeader) {
  std::vector<unsigned char> png;
  cv::imencode(".png", withRects({kBar}), png);
  // Rewrite IHDR to claim 10000 x 10000 pixels (100 megapixels).
  for (int i = 0; i < 4; ++i) {
    png[16 + i] = static_cast<unsigned char>((10000u >> (24 - 8 * i)) & 0xFF);
    png[20 + i] = static_cast<unsigned char>((10000u >> (24 - 8 * i)) & 0xFF);
  }
  try {
    decodeImage(png);
    FAIL() << "accepted a 100 megapixel header";
  } catch (const DecomposeError& e) {
    EXPECT_NE(std::string(e.what()).find("megapixels"), std::string::npos) << e.what();
  }
}

TEST(DecomposeInput, ColourAndAlphaAreFlattenedToGrey) {
  cv::Mat bgra(100, 100, CV_8UC4, cv::Scalar(0, 0, 0, 0));  // transparent black = paper
  cv::rectangle(bgra, cv::Rect(20, 45, 60, 10), cv::Scalar(20, 20, 20, 255), cv::FILLED);
  const cv::Mat grey = toGrey(bgra);
  EXPECT_EQ(grey.type(), CV_8UC1);
  EXPECT_EQ(grey.at<unsigned char>(5, 5), 255);
  EXPECT_LT(grey.at<unsigned char>(50, 50), 40);
  EXPECT_EQ(decompose(bgra, paperMethod()).strokes.size(), 1u);
}

}  // namespace
}  // namespace shufa::decompose

namespace shufa::decompose {
namespace {

TEST(DecomposeWidth, ProfileIsTheStrokeWidthAlongItsSkeleton) {
  // A bar 12 px thick, then 20 px thick: the profile follows the thickness.
  cv::Mat mask = cv::Mat::zeros(160, 160, CV_8UC1);
  cv::rectangle(mask, cv::Rect(10, 70, 60, 12), cv::Scalar(255), cv::FILLED);
  cv::rectangle(mask, cv::Rect(70, 66, 60, 20), cv::Scalar(255), cv::FILLED);
  const std::vector<cv::Point2d> points{{30, 75.5}, {100, 75.5}};
  const auto widths = widthProfile(mask, points);
  ASSERT_EQ(widths.size(), 2u);
  EXPECT_NEAR(widths[0], 12, 1.0);
  EXPECT_NEAR(widths[1], 20, 1.0);
}

TEST(DecomposeWidth, EveryStrokeHasOneWidthPerSkeletonPointInInputPixels) {
  // The same bar at two scales: widths scale with the input, not the working frame.
  for (int scale : {1, 4}) {
    cv::Mat image(160 * scale, 160 * scale, CV_8UC1, cv::Scalar(255));
    cv::rectangle(image, cv::Rect(20 * scale, 74 * scale, 120 * scale, 12 * scale), cv::Scalar(0),
                  cv::FILLED);
    const DecompositionResult result = decompose(image);
    ASSERT_EQ(result.strokes.size(), 1u);
    const Stroke& s = result.strokes[0];
    ASSERT_EQ(s.width_input.size(), s.skeleton_input.size());
    const double middle = s.width_input[s.width_input.size() / 2];
    EXPECT_NEAR(middle, 12.0 * scale, 1.5 * scale);
  }
}

}  // namespace
}  // namespace shufa::decompose
