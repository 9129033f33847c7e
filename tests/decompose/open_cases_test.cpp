// The cases the paper leaves open (docs/algorithms.md): |chi| = 1 and 3, ties, degenerate
// contours, and arbitrary shapes that must never crash the pipeline.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>

#include "decompose/shapes.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

using namespace test_shapes;

// A closed contour through the given vertices, one pixel per step.
Contour polygonContour(const std::vector<cv::Point>& vertices) {
  Contour contour;
  for (size_t i = 0; i < vertices.size(); ++i) {
    cv::LineIterator line(vertices[i], vertices[(i + 1) % vertices.size()], 8);
    for (int k = 0; k < line.count - 1; ++k, ++line) contour.points.push_back(line.pos());
  }
  return contour;
}

int indexOf(const Contour& contour, cv::Point p) {
  for (size_t i = 0; i < contour.points.size(); ++i) {
    if (contour.points[i] == p) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no contour point " << p;
  return 0;
}

TEST(DecomposeOpenCases, LoneCrossCornerIsDropped) {
  const std::vector<Contour> contours{polygonContour({{10, 10}, {100, 10}, {100, 100}})};
  const std::vector<ContourIndex> corners{{0, indexOf(contours[0], {100, 10})}};
  const LinkTable table = linkCrossCorners(corners, contours, DecomposeParams{});
  EXPECT_EQ(table.arrivalLinks(), std::vector<int>{-1});
  EXPECT_TRUE(table.links.empty());
}

TEST(DecomposeOpenCases, TripleLinksItsClosestPairAndLeavesTheThird) {
  const Contour contour = polygonContour({{20, 20}, {120, 20}, {120, 120}, {20, 120}});
  const std::vector<Contour> contours{contour};
  // Corners 1 and 2 lie within 25 px of corner 0 (8 and 20 px) but 28 px from each other.
  const std::vector<ContourIndex> corners{{0, indexOf(contour, {40, 20})},
                                          {0, indexOf(contour, {48, 20})},
                                          {0, indexOf(contour, {20, 20})}};
  const LinkTable table = linkCrossCorners(corners, contours, DecomposeParams{});
  EXPECT_EQ(table.arrivalLinks(), (std::vector<int>{1, 0, -1}));
  ASSERT_EQ(table.links.size(), 2u);
  EXPECT_EQ(table.links[0].rule, "closest");
}

TEST(DecomposeOpenCases, TripleWithAFourthJustOutOfReachIsACrossing) {
  // The plus sign's four inner corners, 18 px apart: the diagonal is 25.5 px, just beyond
  // the 25 px radius from corner 0, yet within it from corners 1 and 3.
  const std::vector<Contour> contours{polygonContour({{98, 71}, {98, 89}, {140, 89}, {140, 71}}),
                                      polygonContour({{80, 71}, {80, 89}, {62, 89}, {62, 71}})};
  // Incoming directions are taken along the contours; what matters here is grouping.
  const std::vector<ContourIndex> corners{{0, indexOf(contours[0], {98, 71})},
                                          {0, indexOf(contours[0], {98, 89})},
                                          {1, indexOf(contours[1], {80, 89})},
                                          {1, indexOf(contours[1], {80, 71})}};
  const LinkTable table = linkCrossCorners(corners, contours, DecomposeParams{});
  ASSERT_EQ(table.links.size(), 4u);
  std::vector<int> targets = table.arrivalLinks();
  std::sort(targets.begin(), targets.end());
  EXPECT_EQ(targets, (std::vector<int>{0, 1, 2, 3}));  // a permutation: each target once
  for (size_t k = 0; k < 4; ++k) EXPECT_NE(table.arrivalLinks()[k], static_cast<int>(k));
  for (const auto& link : table.links) EXPECT_EQ(link.rule, "slope");
}

TEST(DecomposeOpenCases, MoreThanFourLinksTheExtremesFirst) {
  const Contour contour = polygonContour({{20, 20}, {140, 20}, {140, 140}, {20, 140}});
  const std::vector<Contour> contours{contour};
  std::vector<ContourIndex> corners;
  for (int x : {60, 64, 68, 72, 76}) corners.push_back({0, indexOf(contour, {x, 20})});
  const LinkTable table = linkCrossCorners(corners, contours, DecomposeParams{});
  ASSERT_FALSE(table.links.empty());
  EXPECT_EQ(table.links[0].rule, "extremes");
  EXPECT_EQ(table.arrivalLinks()[0], 4);
  EXPECT_EQ(table.arrivalLinks()[4], 0);
}

TEST(DecomposeOpenCases, OnePixelLinesAndDotsDoNotBreakTheWalk) {
  cv::Mat image(160, 160, CV_8UC1, cv::Scalar(255));
  cv::line(image, {10, 10}, {150, 140}, cv::Scalar(0), 1);
  cv::line(image, {10, 150}, {150, 20}, cv::Scalar(0), 1);
  cv::circle(image, {80, 30}, 3, cv::Scalar(0), cv::FILLED);
  const DecompositionResult result = decompose(image, paperMethod());
  EXPECT_GE(result.strokes.size(), 1u);
  for (const auto& s : result.strokes) EXPECT_EQ(s.points_input.size(), 15u);
}

TEST(DecomposeOpenCases, RandomShapesNeverCrash) {
  std::mt19937 random(20261214);
  std::uniform_int_distribution<int> coordinate(0, 199), thickness(1, 14), count(1, 12);
  for (int trial = 0; trial < 300; ++trial) {
    cv::Mat image(200, 200, CV_8UC1, cv::Scalar(255));
    for (int k = count(random); k > 0; --k) {
      const cv::Point a(coordinate(random), coordinate(random)),
          b(coordinate(random), coordinate(random));
      if (k % 3 == 0) {
        cv::circle(image, a, thickness(random) * 3, cv::Scalar(0), thickness(random) / 2 + 1);
      } else {
        cv::line(image, a, b, cv::Scalar(0), thickness(random));
      }
    }
    try {
      const DecompositionResult result = decompose(image, paperMethod());
      for (const auto& s : result.strokes) {
        ASSERT_EQ(s.mask_input.size(), image.size());
        ASSERT_EQ(s.points_input.size(), 15u);
      }
    } catch (const DecomposeError&) {
      // A clear refusal is acceptable (e.g. everything was a speck); nothing else is.
    }
  }
}

}  // namespace
}  // namespace shufa::decompose
