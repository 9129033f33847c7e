// Arc length along a polyline and points equidistant along it: the one resampling that the
// skeleton's 15 points (Eq. 5), a gesture's stored stroke (Eq. 2) and the board path share.
#pragma once

#include <opencv2/core/types.hpp>

#include <vector>

namespace shufa::core {

/// The arc length from the first point to each point (the first is 0, the last the length).
std::vector<double> arcLengths(const std::vector<cv::Point2d>& polyline);

/// The length of a polyline (0 for fewer than two points).
double polylineLength(const std::vector<cv::Point2d>& polyline);

/// `count` points equally spaced by arc length from the first point to exactly the last; a
/// polyline of no length gives `count` copies of its first point, `count` 1 the first point
/// alone, an empty polyline or `count` <= 0 nothing.
std::vector<cv::Point2d> resampleEquidistant(const std::vector<cv::Point2d>& polyline, int count);

/// The point at arc length `distance` from the first (clamped to the polyline's ends), where
/// `arc` is arcLengths(polyline).
cv::Point2d pointAtArcLength(const std::vector<cv::Point2d>& polyline,
                             const std::vector<double>& arc, double distance);

}  // namespace shufa::core
