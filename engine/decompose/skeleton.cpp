// Stroke filling and skeleton extraction (II-C-4), and the 15-point representation (II-D).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "decompose/steps.hpp"
#include "math/mask_box.hpp"

namespace shufa::decompose {

cv::Mat fillStroke(const std::vector<cv::Point>& stroke_contour, const cv::Mat& binary,
                   int grow_px) {
  cv::Mat mask = cv::Mat::zeros(binary.size(), CV_8UC1);
  if (stroke_contour.empty()) return mask;
  // Nothing beyond the contour's box, grown, can be filled: the work stays inside it.
  const cv::Rect box =
      math::grownWithin(cv::boundingRect(stroke_contour), std::max(0, grow_px), binary.size());
  if (box.empty()) return mask;
  std::vector<std::vector<cv::Point>> polygons{stroke_contour};
  for (cv::Point& p : polygons.front()) p -= box.tl();
  cv::Mat filled = cv::Mat::zeros(box.size(), CV_8UC1);
  cv::fillPoly(filled, polygons, cv::Scalar(255), cv::LINE_8);
  // The outline itself is ink; fillPoly's edge rule may leave some of it out.
  cv::polylines(filled, polygons, true, cv::Scalar(255), 1, cv::LINE_8);
  if (grow_px > 0) {
    cv::dilate(
        filled, filled,
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow_px + 1, 2 * grow_px + 1)),
        cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  cv::bitwise_and(filled, binary(box), mask(box));
  return mask;
}

std::vector<cv::Point2d> scanSkeleton(const cv::Mat& mask, double rho_threshold) {
  const cv::Rect box = math::maskBox(mask);
  std::vector<cv::Point2d> skeleton;
  if (box.area() == 0) return skeleton;
  const double rho = box.height / static_cast<double>(box.width);
  const bool by_columns = rho <= rho_threshold;
  const int lines = by_columns ? box.width : box.height;
  const int length = by_columns ? box.height : box.width;
  auto ink = [&](int line, int along) {
    return by_columns ? mask.at<unsigned char>(box.y + along, box.x + line) != 0
                      : mask.at<unsigned char>(box.y + line, box.x + along) != 0;
  };
  double previous_mid = -1;
  for (int line = 0; line < lines; ++line) {
    // The midpoint of each ink run on this scan line; keep the one nearest the last point.
    double best_mid = -1, best_distance = 1e18;
    for (int along = 0; along < length;) {
      if (!ink(line, along)) {
        ++along;
        continue;
      }
      const int run_start = along;
      while (along < length && ink(line, along)) ++along;
      const double mid = (run_start + along - 1) / 2.0;
      const double distance =
          previous_mid < 0 ? -(along - run_start) : std::abs(mid - previous_mid);
      if (distance < best_distance) {
        best_distance = distance;
        best_mid = mid;
      }
    }
    if (best_mid < 0) continue;
    previous_mid = best_mid;
    skeleton.push_back(by_columns ? cv::Point2d(box.x + line, box.y + best_mid)
                                  : cv::Point2d(box.x + best_mid, box.y + line));
  }
  return skeleton;
}

namespace {

/// The CV_32F image at p by bilinear interpolation, its edge pixels repeated beyond it.
double bilinear(const cv::Mat& image, cv::Point2d p) {
  const double x = std::clamp(p.x, 0.0, image.cols - 1.0);
  const double y = std::clamp(p.y, 0.0, image.rows - 1.0);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const double ax = x - x0, ay = y - y0;
  const float* top = image.ptr<float>(y0);
  const float* bottom = image.ptr<float>(y1);
  return (1 - ay) * ((1 - ax) * top[x0] + ax * top[x1]) +
         ay * ((1 - ax) * bottom[x0] + ax * bottom[x1]);
}

}  // namespace

std::vector<double> widthProfile(const cv::Mat& mask, const std::vector<cv::Point2d>& points) {
  std::vector<double> widths;
  if (points.empty()) return widths;
  // Only the stroke's neighbourhood matters: a large photo's full-frame transform is waste.
  cv::Rect box = math::maskBox(mask);
  box = math::grownWithin(box, 2, mask.size());
  cv::Mat inside;
  cv::copyMakeBorder(mask(box), inside, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat distance;
  cv::distanceTransform(inside, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  for (const auto& p : points) {
    widths.push_back(2.0 * bilinear(distance, p - cv::Point2d(box.x - 1, box.y - 1)));
  }
  return widths;
}

bool runsBackwards(const std::vector<cv::Point2d>& skeleton, const std::vector<double>& widths,
                   const DecomposeParams& params) {
  if (skeleton.size() < 2 || widths.size() != skeleton.size()) return false;
  const cv::Point2d run = skeleton.back() - skeleton.front();
  // A column scan runs left to right, a row scan top to bottom; the chord tells which.
  const bool rising = std::abs(run.x) >= std::abs(run.y)
                          ? run.y < -params.direction.direction_rise_ratio * std::abs(run.x)
                          : run.x < -params.direction.direction_rise_ratio * std::abs(run.y);
  if (!rising) return false;
  const size_t end_points = std::max<size_t>(1, widths.size() / 4);
  double first_width = 0, last_width = 0;
  for (size_t i = 0; i < end_points; ++i) {
    first_width += widths[i];
    last_width += widths[widths.size() - 1 - i];
  }
  return last_width > params.direction.direction_thickness_ratio * first_width;
}

std::vector<cv::Point2d> toDeltaRepresentation(const std::vector<cv::Point2d>& points) {
  std::vector<cv::Point2d> representation;
  for (size_t i = 0; i < points.size(); ++i) {
    representation.push_back(i == 0 ? points[0] : points[i] - points[i - 1]);
  }
  return representation;
}

}  // namespace shufa::decompose
