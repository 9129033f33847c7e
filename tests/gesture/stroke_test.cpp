// The 15-point representation (Eq. 2) and the Eq. 3-4 scaling, against values worked out by
// hand.
#include "gesture/gesture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace shufa::gesture {
namespace {

void expectPoint(const cv::Point2d& actual, const cv::Point2d& expected, double tolerance = 1e-9) {
  EXPECT_NEAR(actual.x, expected.x, tolerance);
  EXPECT_NEAR(actual.y, expected.y, tolerance);
}

TEST(GestureSampleStroke, StraightLineWithUnevenVertices) {
  // Length 14 with vertices at 0, 1, 10, 14: the 15 points fall on 0, 1, ..., 14.
  const StrokeSamples samples = sampleStroke({{0, 0}, {1, 0}, {10, 0}, {14, 0}});
  ASSERT_EQ(samples.points.size(), 15u);
  ASSERT_EQ(samples.deltas.size(), 15u);
  for (int k = 0; k < 15; ++k) expectPoint(samples.points[k], {double(k), 0});
  // Eq. 2: the start, then 14 steps of (1, 0).
  expectPoint(samples.deltas[0], {0, 0});
  for (int k = 1; k < 15; ++k) expectPoint(samples.deltas[k], {1, 0});
}

TEST(GestureSampleStroke, AroundACorner) {
  // (0,0) -> (7,0) -> (7,7), length 14: points 0-7 on the x axis, 8-14 up the second leg.
  const StrokeSamples samples = sampleStroke({{0, 0}, {7, 0}, {7, 7}});
  for (int k = 0; k <= 7; ++k) expectPoint(samples.points[k], {double(k), 0});
  for (int k = 8; k < 15; ++k) expectPoint(samples.points[k], {7, double(k - 7)});
}

TEST(GestureSampleStroke, ArcIsEquallySpacedAndKeepsItsEnds) {
  // A quarter circle of radius 10, its 200 vertices crowded towards the start.
  std::vector<cv::Point2d> arc;
  for (int i = 0; i < 200; ++i) {
    const double t = i / 199.0, angle = CV_PI / 2 * t * t;
    arc.emplace_back(10 * std::cos(angle), 10 * std::sin(angle));
  }
  const StrokeSamples samples = sampleStroke(arc, 15);
  ASSERT_EQ(samples.points.size(), 15u);
  EXPECT_EQ(samples.points.front(), arc.front());
  EXPECT_EQ(samples.points.back(), arc.back());
  // 14 equal arcs of (pi/2)/14 rad: chords of 2 * 10 * sin(pi/56) = 1.1204.
  const double expected = 20 * std::sin(CV_PI / 56);
  for (int k = 1; k < 15; ++k) {
    const double spacing = cv::norm(samples.points[k] - samples.points[k - 1]);
    EXPECT_NEAR(spacing, expected, 0.01 * expected) << "step " << k;
  }
  // And the points lie on the circle.
  for (const auto& point : samples.points) EXPECT_NEAR(cv::norm(point), 10, 0.01);
}

TEST(GestureSampleStroke, OtherCountsAndDegeneratePaths) {
  const StrokeSamples five = sampleStroke({{0, 0}, {14, 0}}, 5);
  ASSERT_EQ(five.points.size(), 5u);
  for (int k = 0; k < 5; ++k) expectPoint(five.points[k], {3.5 * k, 0});
  // Repeated vertices (zero-length segments) are stepped over.
  const StrokeSamples repeated = sampleStroke({{0, 0}, {0, 0}, {2, 0}, {2, 0}, {4, 0}}, 5);
  for (int k = 0; k < 5; ++k) expectPoint(repeated.points[k], {double(k), 0});
  // A single point (a dot) is 15 copies of it, with zero deltas.
  const StrokeSamples dot = sampleStroke({{3, 4}});
  ASSERT_EQ(dot.points.size(), 15u);
  for (const auto& point : dot.points) expectPoint(point, {3, 4});
  for (int k = 1; k < 15; ++k) expectPoint(dot.deltas[k], {0, 0});

  EXPECT_THROW(sampleStroke({}), std::invalid_argument);
  EXPECT_THROW(sampleStroke({{0, 0}, {1, 1}}, 1), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(sampleStroke({{0, 0}, {nan, 1}}), std::invalid_argument);
}

TEST(GestureSampleStroke, DeltasSumBackToThePoints) {
  const StrokeSamples samples = sampleStroke({{2, 3}, {5, 7}, {9, 4}});
  const auto points = strokePoints(samples.deltas);
  ASSERT_EQ(points.size(), samples.points.size());
  for (size_t i = 0; i < points.size(); ++i) expectPoint(points[i], samples.points[i], 1e-12);
  expectPoint(points.back(), {9, 4}, 1e-12);
}

TEST(GestureStrokeScale, RatioOfExtentsPerAxis) {
  // Stored (0,0) -> (10,4), new (5,5) -> (35,7): alpha = 30 / 10 = 3, beta = 2 / 4 = 0.5. The
  // printed Eq. 4 would take sqrt(5^2 - 35^2), the root of a negative number.
  StrokeScale scale = strokeScale({0, 0}, {10, 4}, {5, 5}, {35, 7});
  EXPECT_DOUBLE_EQ(scale.alpha, 3);
  EXPECT_DOUBLE_EQ(scale.beta, 0.5);
  // Magnitudes: a stored stroke drawn the other way scales the same.
  scale = strokeScale({10, 4}, {0, 0}, {5, 5}, {35, 7});
  EXPECT_DOUBLE_EQ(scale.alpha, 3);
  EXPECT_DOUBLE_EQ(scale.beta, 0.5);
}

TEST(GestureStrokeScale, VerticalStrokeHasNoXExtentToScale) {
  // Stored (2,0) -> (2,10): x extent 0, alpha stays 1; new (3,0) -> (3,20): beta = 20/10 = 2.
  StrokeScale scale = strokeScale({2, 0}, {2, 10}, {3, 0}, {3, 20});
  EXPECT_DOUBLE_EQ(scale.alpha, 1);
  EXPECT_DOUBLE_EQ(scale.beta, 2);
  EXPECT_TRUE(std::isfinite(scale.alpha));
  // A horizontal one likewise in y; an extent under min_extent counts as none.
  scale = strokeScale({0, 5}, {8, 5 + 1e-9}, {0, 0}, {4, 3});
  EXPECT_DOUBLE_EQ(scale.alpha, 0.5);
  EXPECT_DOUBLE_EQ(scale.beta, 1);
  scale = strokeScale({0, 0}, {8, 0.5}, {0, 0}, {4, 3}, 1.0);
  EXPECT_DOUBLE_EQ(scale.beta, 1);

  // Eq. 3 on a vertical stroke with a wobble: points (2,0), (2.5,5), (2,10), deltas (2,0),
  // (0.5,5), (-0.5,5). Onto (3,0) -> (3,20): x deltas kept, y deltas doubled.
  StrokeSamples stored;
  stored.points = {{2, 0}, {2.5, 5}, {2, 10}};
  stored.deltas = {{2, 0}, {0.5, 5}, {-0.5, 5}};
  const auto scaled = scaledStroke(stored, {3, 0}, {3, 20});
  ASSERT_EQ(scaled.size(), 3u);
  expectPoint(scaled[0], {3, 0});
  expectPoint(scaled[1], {0.5, 10});
  expectPoint(scaled[2], {-0.5, 10});
  const auto points = strokePoints(scaled);
  expectPoint(points[1], {3.5, 10});
  expectPoint(points[2], {3, 20});  // ends on the new end
}

TEST(GestureStrokeScale, ScaledStrokeEndsOnTheNewEnd) {
  // Points (0,0), (4,1), (10,4); onto (5,5) -> (35,7) with alpha 3, beta 0.5: deltas (12,0.5)
  // and (18,1.5), positions (5,5), (17,5.5), (35,7).
  StrokeSamples stored;
  stored.points = {{0, 0}, {4, 1}, {10, 4}};
  stored.deltas = {{0, 0}, {4, 1}, {6, 3}};
  const auto points = strokePoints(scaledStroke(stored, {5, 5}, {35, 7}));
  expectPoint(points[0], {5, 5});
  expectPoint(points[1], {17, 5.5});
  expectPoint(points[2], {35, 7});

  // A sampled 15-point horizontal stroke of length 14 stretched to 28: every step (2, 0).
  const auto scaled = scaledStroke(sampleStroke({{0, 0}, {14, 0}}), {1, 1}, {29, 1});
  ASSERT_EQ(scaled.size(), 15u);
  expectPoint(scaled[0], {1, 1});
  for (int k = 1; k < 15; ++k) expectPoint(scaled[k], {2, 0});

  EXPECT_THROW(scaledStroke(StrokeSamples{}, {0, 0}, {1, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace shufa::gesture
