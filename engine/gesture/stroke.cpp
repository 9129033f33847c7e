// The paper's stroke representation (II-D): 15 points equidistant along the path, stored as
// the first point and 14 deltas (Eq. 2), and the scaling of a stored stroke onto a new start
// and end (Eq. 3, with Eq. 4 read as the ratio of extents, NOTES section 2).
#include <cmath>
#include <stdexcept>

#include "core/polyline.hpp"
#include "gesture/gesture.hpp"

namespace shufa::gesture {

StrokeSamples sampleStroke(const std::vector<cv::Point2d>& path, int count) {
  if (count < 2) throw std::invalid_argument("sampleStroke: count must be at least 2");
  if (path.empty()) throw std::invalid_argument("sampleStroke: empty path");
  for (const auto& p : path) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      throw std::invalid_argument("sampleStroke: non-finite point");
    }
  }
  StrokeSamples samples;
  samples.points = core::resampleEquidistant(path, count);
  samples.deltas.push_back(samples.points.front());
  for (size_t i = 1; i < samples.points.size(); ++i) {
    samples.deltas.push_back(samples.points[i] - samples.points[i - 1]);
  }
  return samples;
}

StrokeScale strokeScale(cv::Point2d stored_start, cv::Point2d stored_end, cv::Point2d new_start,
                        cv::Point2d new_end, double min_extent) {
  auto ratio = [min_extent](double stored_extent, double new_extent) {
    // A stroke with no extent along an axis (a vertical one in x) has nothing to scale: keep
    // its small wobble as demonstrated rather than divide by ~0.
    return std::abs(stored_extent) < min_extent ? 1.0
                                                : std::abs(new_extent) / std::abs(stored_extent);
  };
  return {ratio(stored_end.x - stored_start.x, new_end.x - new_start.x),
          ratio(stored_end.y - stored_start.y, new_end.y - new_start.y)};
}

std::vector<cv::Point2d> scaledStroke(const StrokeSamples& stored, cv::Point2d new_start,
                                      cv::Point2d new_end, double min_extent) {
  if (stored.points.empty() || stored.deltas.size() != stored.points.size()) {
    throw std::invalid_argument("scaledStroke: empty or inconsistent StrokeSamples");
  }
  const StrokeScale scale =
      strokeScale(stored.points.front(), stored.points.back(), new_start, new_end, min_extent);
  std::vector<cv::Point2d> out = {new_start};
  for (size_t i = 1; i < stored.deltas.size(); ++i) {
    out.emplace_back(scale.alpha * stored.deltas[i].x, scale.beta * stored.deltas[i].y);
  }
  return out;
}

std::vector<cv::Point2d> strokePoints(const std::vector<cv::Point2d>& deltas) {
  std::vector<cv::Point2d> points;
  for (const auto& delta : deltas) {
    points.push_back(points.empty() ? delta : points.back() + delta);
  }
  return points;
}

}  // namespace shufa::gesture
