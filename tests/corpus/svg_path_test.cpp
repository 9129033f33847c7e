// flattenSvgPath on shapes whose geometry is known by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "corpus/corpus.hpp"

namespace shufa::corpus {
namespace {

double polygonArea(const Polygon& polygon) {
  double twice_area = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const cv::Point2d& a = polygon[i];
    const cv::Point2d& b = polygon[(i + 1) % polygon.size()];
    twice_area += a.x * b.y - b.x * a.y;
  }
  return std::abs(twice_area) / 2;
}

double distanceToSegment(cv::Point2d p, cv::Point2d a, cv::Point2d b) {
  const cv::Point2d ab = b - a;
  const double length_squared = ab.dot(ab);
  const double t = length_squared == 0 ? 0 : std::clamp((p - a).dot(ab) / length_squared, 0.0, 1.0);
  return cv::norm(p - (a + t * ab));
}

double distanceToPolygon(cv::Point2d p, const Polygon& polygon) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    best = std::min(best, distanceToSegment(p, polygon[i], polygon[(i + 1) % polygon.size()]));
  }
  return best;
}

void expectSquare(const std::vector<Polygon>& polygons) {
  ASSERT_EQ(polygons.size(), 1u);
  ASSERT_EQ(polygons[0].size(), 4u);
  EXPECT_EQ(polygons[0][0], cv::Point2d(0, 0));
  EXPECT_EQ(polygons[0][1], cv::Point2d(10, 0));
  EXPECT_EQ(polygons[0][2], cv::Point2d(10, 10));
  EXPECT_EQ(polygons[0][3], cv::Point2d(0, 10));
  EXPECT_DOUBLE_EQ(polygonArea(polygons[0]), 100.0);
}

TEST(SvgPath, AbsoluteSquare) { expectSquare(flattenSvgPath("M 0 0 L 10 0 L 10 10 L 0 10 Z")); }

TEST(SvgPath, SquareWithCommasAndImplicitRepeats) {
  expectSquare(flattenSvgPath("M0,0L10,0,10,10,0,10Z"));
  expectSquare(flattenSvgPath("M 0 0 10 0 10 10 0 10 z"));  // Pairs after M are line-tos.
  expectSquare(flattenSvgPath("  M0 0\n\tL10 0 L10 10 L0 10 L0 0 Z  "));  // Closing point dropped.
}

TEST(SvgPath, RelativeAndAxisCommands) {
  expectSquare(flattenSvgPath("m 0 0 l 10 0 l 0 10 l -10 0 z"));
  expectSquare(flattenSvgPath("M 0 0 H 10 V 10 H 0 Z"));
  expectSquare(flattenSvgPath("M 0 0 h 10 v 10 h -10 z"));
}

TEST(SvgPath, CompactNumbers) {
  // "-" starts a new number and a second "." does too: 5.5.5 is 5.5 then .5.
  const auto polygons = flattenSvgPath("M-1-2L5.5.5L1e1,2E0z");
  ASSERT_EQ(polygons.size(), 1u);
  ASSERT_EQ(polygons[0].size(), 3u);
  EXPECT_EQ(polygons[0][0], cv::Point2d(-1, -2));
  EXPECT_EQ(polygons[0][1], cv::Point2d(5.5, 0.5));
  EXPECT_EQ(polygons[0][2], cv::Point2d(10, 2));
}

TEST(SvgPath, SeveralSubpaths) {
  const auto polygons = flattenSvgPath("M 0 0 L 10 0 L 10 10 Z M 20 0 L 30 0 L 30 10 Z");
  ASSERT_EQ(polygons.size(), 2u);
  EXPECT_DOUBLE_EQ(polygonArea(polygons[0]), 50.0);
  EXPECT_EQ(polygons[1][0], cv::Point2d(20, 0));
  // A new M without Z also closes the previous subpath.
  EXPECT_EQ(flattenSvgPath("M 0 0 L 10 0 L 10 10 M 20 0 L 30 0 L 30 10").size(), 2u);
  EXPECT_TRUE(flattenSvgPath("").empty());
}

// Q from (0,0) over control (50,100) to (100,0): B(1/2) = (0 + 2*50 + 100)/4, (2*100)/4
// = (50, 50), and the curve is the parabola y = x (100 - x) / 50.
TEST(SvgPath, QuadraticMidpointAndTolerance) {
  const double tolerance = 0.25;
  const auto polygons = flattenSvgPath("M 0 0 Q 50 100 100 0 Z", tolerance);
  ASSERT_EQ(polygons.size(), 1u);
  const Polygon& polygon = polygons[0];
  ASSERT_GT(polygon.size(), 4u);
  double highest_y = 0;
  for (const cv::Point2d& point : polygon) {
    EXPECT_NEAR(point.y, point.x * (100 - point.x) / 50, 1e-9);  // Vertices lie on the curve.
    highest_y = std::max(highest_y, point.y);
  }
  EXPECT_NEAR(highest_y, 50.0, tolerance);
  for (int i = 0; i <= 1000; ++i) {
    const double x = i / 10.0;
    EXPECT_LE(distanceToPolygon({x, x * (100 - x) / 50}, polygon), tolerance);
  }
  // Area under the parabola: 2/3 * base * height.
  EXPECT_NEAR(polygonArea(polygon), 2.0 / 3.0 * 100 * 50, tolerance * 250);
  // A finer tolerance gives more vertices.
  EXPECT_GT(flattenSvgPath("M 0 0 Q 50 100 100 0 Z", 0.01)[0].size(), polygon.size());
}

// C from (0,0) via (0,100), (100,100) to (100,0): B(1/2) = (3*0 + 3*100 + 100)/8 * ...,
// i.e. x = (0 + 0 + 300 + 100)/8 = 50, y = (0 + 300 + 300 + 0)/8 = 75.
TEST(SvgPath, CubicMidpointAndTolerance) {
  const double tolerance = 0.25;
  const auto polygons = flattenSvgPath("M 0 0 C 0 100 100 100 100 0 Z", tolerance);
  ASSERT_EQ(polygons.size(), 1u);
  const Polygon& polygon = polygons[0];
  double highest_y = 0;
  for (const cv::Point2d& point : polygon) highest_y = std::max(highest_y, point.y);
  EXPECT_NEAR(highest_y, 75.0, tolerance);
  for (int i = 0; i <= 1000; ++i) {
    const double t = i / 1000.0, u = 1 - t;
    const cv::Point2d on_curve(3 * u * t * t * 100 + t * t * t * 100,
                               3 * u * u * t * 100 + 3 * u * t * t * 100);
    EXPECT_LE(distanceToPolygon(on_curve, polygon), tolerance);
  }
  // Relative form of the same curve.
  const auto relative = flattenSvgPath("m 0 0 c 0 100 100 100 100 0 z", tolerance);
  ASSERT_EQ(relative.size(), 1u);
  ASSERT_EQ(relative[0].size(), polygon.size());
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    EXPECT_NEAR(cv::norm(relative[0][i] - polygon[i]), 0, 1e-9);
  }
}

TEST(SvgPath, StraightCurvesStayCheap) {
  // Collinear control points: no curvature, one segment.
  const auto polygons = flattenSvgPath("M 0 0 Q 5 0 10 0 L 10 10 Z");
  ASSERT_EQ(polygons.size(), 1u);
  EXPECT_EQ(polygons[0].size(), 3u);
}

TEST(SvgPath, MalformedInputThrows) {
  for (const char* bad :
       {"L 0 0 L 1 1 Z", "M 0", "M 0 0 L 1", "M 0 0 Q 1 2 Z", "M 0 0 C 1 2 3 4", "M 0 0 X 1 2",
        "M 0 0 L a b", "M 0 0 L 1e 2", "M 0 0 Z 5", "M 0 0 A 1 1 0 0 0 2 2", "M 0 0 L - 1",
        "M 0 0 L . 1", "0 0 L 1 1", "M 0 0 L 1 1 #"}) {
    EXPECT_THROW(flattenSvgPath(bad), CorpusError) << bad;
  }
  EXPECT_THROW(flattenSvgPath("M 0 0 L 1 1 Z", 0.0), CorpusError);
  try {
    flattenSvgPath("M 0 0 X 1 2");
    FAIL() << "expected CorpusError";
  } catch (const CorpusError& error) {
    EXPECT_NE(std::string(error.what()).find("unsupported command 'X'"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace shufa::corpus
