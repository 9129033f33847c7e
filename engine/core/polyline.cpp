#include "core/polyline.hpp"

#include <algorithm>
#include <cmath>

namespace shufa::core {

std::vector<double> arcLengths(const std::vector<cv::Point2d>& polyline) {
  std::vector<double> arc(polyline.size(), 0);
  for (size_t i = 1; i < polyline.size(); ++i) {
    const cv::Point2d d = polyline[i] - polyline[i - 1];
    arc[i] = arc[i - 1] + std::hypot(d.x, d.y);
  }
  return arc;
}

double polylineLength(const std::vector<cv::Point2d>& polyline) {
  return polyline.empty() ? 0 : arcLengths(polyline).back();
}

cv::Point2d pointAtArcLength(const std::vector<cv::Point2d>& polyline,
                             const std::vector<double>& arc, double distance) {
  if (polyline.empty()) return {};
  if (polyline.size() == 1 || arc.size() != polyline.size() || !(distance > 0)) {
    return polyline.front();
  }
  if (distance >= arc.back()) return polyline.back();
  // The first point at least `distance` along; the point lies on the segment that ends there.
  const size_t end = static_cast<size_t>(std::max<std::ptrdiff_t>(
      1, std::lower_bound(arc.begin(), arc.end(), distance) - arc.begin()));
  const double span = arc[end] - arc[end - 1];
  const double t = span > 0 ? std::clamp((distance - arc[end - 1]) / span, 0.0, 1.0) : 0;
  return polyline[end - 1] + t * (polyline[end] - polyline[end - 1]);
}

std::vector<cv::Point2d> resampleEquidistant(const std::vector<cv::Point2d>& polyline, int count) {
  std::vector<cv::Point2d> points;
  if (polyline.empty() || count <= 0) return points;
  const std::vector<double> arc = arcLengths(polyline);
  const double total = arc.back();
  points.reserve(static_cast<size_t>(count));
  for (int k = 0; k < count; ++k) {
    if (total == 0 || k == 0) {
      points.push_back(polyline.front());
    } else if (k == count - 1) {
      points.push_back(polyline.back());  // exactly the end, not the end plus rounding
    } else {
      points.push_back(pointAtArcLength(polyline, arc, total * k / (count - 1)));
    }
  }
  return points;
}

}  // namespace shufa::core
