// Small geometry shared by the decomposition steps (internal to engine/decompose).
#pragma once

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "decompose/decompose.hpp"

namespace shufa::decompose {

/// The point offset steps along a closed contour from `at` (negative: backwards).
inline cv::Point contourPoint(const std::vector<Contour>& contours, const ContourIndex& at,
                              int offset = 0) {
  const auto& points = contours[at.contour].points;
  const int n = static_cast<int>(points.size());
  return points[((at.index + offset) % n + n) % n];
}

/// Signed turn from direction a to direction b in (-pi, pi]; negative turns left on screen
/// (image y down), i.e. against the ink when the ink lies on the right.
inline double signedTurn(cv::Point2d a, cv::Point2d b) {
  return std::atan2(a.x * b.y - a.y * b.x, a.x * b.x + a.y * b.y);
}

/// Unsigned angle between two directions in [0, pi]; pi when either is (nearly) zero.
inline double angleBetween(cv::Point2d a, cv::Point2d b) {
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na < 1e-9 || nb < 1e-9) return CV_PI;
  return std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0));
}

/// Typical stroke width of the ink: a long stroke of width w and length L has area w L and
/// outline 2 L. 0 without contours.
inline double meanStrokeWidth(const cv::Mat& binary, const std::vector<Contour>& contours) {
  double outline = 0;
  for (const auto& c : contours) outline += static_cast<double>(c.points.size());
  return outline > 0 ? 2.0 * cv::countNonZero(binary) / outline : 0;
}

/// The outline of a mask's largest part; empty for an empty mask.
inline std::vector<cv::Point> largestOutline(const cv::Mat& mask) {
  std::vector<std::vector<cv::Point>> found;
  cv::findContours(mask.clone(), found, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (found.empty()) return {};
  return *std::max_element(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return cv::contourArea(a) < cv::contourArea(b);
  });
}

}  // namespace shufa::decompose
