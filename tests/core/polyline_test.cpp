// Arc length and equidistant resampling, against hand-worked polylines.
#include <gtest/gtest.h>

#include <cmath>

#include "core/polyline.hpp"

namespace shufa::core {
namespace {

TEST(Polyline, ArcLengthsAddTheSegments) {
  const std::vector<cv::Point2d> path = {{0, 0}, {3, 4}, {3, 4}, {3, 10}};
  EXPECT_EQ(arcLengths(path), (std::vector<double>{0, 5, 5, 11}));
  EXPECT_EQ(polylineLength(path), 11);
  EXPECT_EQ(polylineLength({}), 0);
  EXPECT_EQ(polylineLength({{1, 1}}), 0);
}

TEST(Polyline, ResamplesEquallyByArcLengthEndsExact) {
  // An L of length 20: 10 right, then 10 down; five points every 5 units.
  const std::vector<cv::Point2d> path = {{0.1, 0.3}, {10.1, 0.3}, {10.1, 10.3}};
  const auto points = resampleEquidistant(path, 5);
  ASSERT_EQ(points.size(), 5u);
  const std::vector<cv::Point2d> expected = {
      {0.1, 0.3}, {5.1, 0.3}, {10.1, 0.3}, {10.1, 5.3}, {10.1, 10.3}};
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_NEAR(points[i].x, expected[i].x, 1e-12) << i;
    EXPECT_NEAR(points[i].y, expected[i].y, 1e-12) << i;
  }
  EXPECT_EQ(points.front(), path.front());  // exactly, not within rounding
  EXPECT_EQ(points.back(), path.back());
}

TEST(Polyline, RepeatedPointsAndDegenerateInputs) {
  // A repeated vertex adds no length and moves no sample.
  const auto with_repeat = resampleEquidistant({{0, 0}, {4, 0}, {4, 0}, {8, 0}}, 3);
  ASSERT_EQ(with_repeat.size(), 3u);
  EXPECT_NEAR(with_repeat[1].x, 4, 1e-12);
  EXPECT_EQ(resampleEquidistant({{2, 3}, {2, 3}}, 4), (std::vector<cv::Point2d>(4, {2, 3})));
  EXPECT_EQ(resampleEquidistant({{2, 3}, {9, 9}}, 1), (std::vector<cv::Point2d>{{2, 3}}));
  EXPECT_TRUE(resampleEquidistant({}, 15).empty());
  EXPECT_TRUE(resampleEquidistant({{0, 0}, {1, 1}}, 0).empty());
}

TEST(Polyline, PointAtArcLengthClampsToTheEnds) {
  const std::vector<cv::Point2d> path = {{0, 0}, {10, 0}, {10, 10}};
  const auto arc = arcLengths(path);
  EXPECT_EQ(pointAtArcLength(path, arc, -3), path.front());
  EXPECT_EQ(pointAtArcLength(path, arc, 25), path.back());
  EXPECT_EQ(pointAtArcLength(path, arc, std::nan("")), path.front());
  const cv::Point2d at = pointAtArcLength(path, arc, 12.5);
  EXPECT_NEAR(at.x, 10, 1e-12);
  EXPECT_NEAR(at.y, 2.5, 1e-12);
}

}  // namespace
}  // namespace shufa::core
