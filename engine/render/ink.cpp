#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "render/render.hpp"

namespace shufa::render {
namespace {

bool touches(const control::Waypoint& w) { return w.pen_down; }

}  // namespace

std::vector<InkStroke> inkUpTo(const control::Arm& arm, const control::JointProgram& program,
                               double t_s) {
  const auto& w = program.waypoints;
  const std::vector<double> times = waypointTimes(program);
  std::vector<InkStroke> ink;
  bool open = false;
  const auto add = [&](const cv::Point2d& point, double height_mm, int character, int stroke) {
    if (!open) {
      ink.push_back({character, stroke, {}, {}});
      open = true;
    }
    ink.back().points_mm.push_back(point);
    ink.back().width_mm.push_back(control::widthForDepth(arm.pen, std::max(0.0, -height_mm)));
  };
  for (size_t i = 0; i < w.size() && times[i] <= t_s; ++i) {
    if (!touches(w[i])) {
      open = false;
      continue;
    }
    add(w[i].board_mm, w[i].height_mm, w[i].character, w[i].stroke);
    // The move in progress: cut where the tip is now (board points are 1 mm apart, so the
    // tip's path between them is straight to well under the ink's width).
    if (i + 1 < w.size() && times[i + 1] > t_s && touches(w[i + 1])) {
      const double span = times[i + 1] - times[i];
      const double f = span > 0 ? (t_s - times[i]) / span : 0;
      if (f > 0) {
        add(w[i].board_mm + (w[i + 1].board_mm - w[i].board_mm) * f,
            w[i].height_mm + (w[i + 1].height_mm - w[i].height_mm) * f, w[i].character,
            w[i].stroke);
      }
    }
  }
  return ink;
}

void drawInk(cv::Mat& image, const std::vector<InkStroke>& ink, const BoardToImage& map) {
  if (image.type() != CV_8U) throw RenderError("drawInk needs a CV_8U image");
  // Sub-pixel coordinates: 4 fractional bits.
  constexpr int kShift = 4;
  const auto fixed = [](const cv::Point2d& p) {
    return cv::Point(cvRound(p.x * (1 << kShift)), cvRound(p.y * (1 << kShift)));
  };
  const cv::Scalar black(0);
  // Far beyond any image: fixed-point coordinates would overflow, so such points are skipped.
  const double limit_px = 1e6;
  const auto inside = [&](const cv::Point2d& p, double r) {
    return std::isfinite(p.x) && std::isfinite(p.y) && std::abs(p.x) < limit_px &&
           std::abs(p.y) < limit_px && std::isfinite(r) && r < limit_px;
  };
  for (const auto& stroke : ink) {
    const auto& points = stroke.points_mm;
    if (stroke.width_mm.size() != points.size())
      throw RenderError("ink widths do not match points");
    for (size_t i = 0; i < points.size(); ++i) {
      const cv::Point2d p = map(points[i]);
      const double r = std::max(0.5, stroke.width_mm[i] * map.px_per_mm / 2);
      if (!inside(p, r)) continue;
      cv::circle(image, fixed(p), cvRound(r * (1 << kShift)), black, cv::FILLED, cv::LINE_AA,
                 kShift);
      if (i == 0) continue;
      const cv::Point2d q = map(points[i - 1]);
      const double rq = std::max(0.5, stroke.width_mm[i - 1] * map.px_per_mm / 2);
      if (!inside(q, rq)) continue;
      const cv::Point2d d = p - q;
      const double length = std::hypot(d.x, d.y);
      if (length < 1e-9) continue;
      const cv::Point2d n(-d.y / length, d.x / length);
      const std::vector<cv::Point> quad = {fixed(q + n * rq), fixed(p + n * r), fixed(p - n * r),
                                           fixed(q - n * rq)};
      cv::fillConvexPoly(image, quad, black, cv::LINE_AA, kShift);
    }
  }
}

cv::Mat paperView(const std::vector<InkStroke>& ink, const std::vector<cv::Rect2d>& boxes_px,
                  const control::Layout& layout, const cv::Size& input_size) {
  if (input_size.width <= 0 || input_size.height <= 0)
    throw RenderError("the paper view needs the input image's size");
  cv::Mat paper(input_size, CV_8U, cv::Scalar(255));
  for (size_t c = 0; c < boxes_px.size(); ++c) {
    // The inverse of the planner's placement.
    const control::CellMapping cell =
        control::cellMapping(boxes_px[c], static_cast<int>(c), layout);
    BoardToImage map;
    map.px_per_mm = 1 / cell.mm_per_px;
    map.offset_px = cell.box_centre_px - cell.cell_centre_mm * map.px_per_mm;
    std::vector<InkStroke> own;
    for (const auto& stroke : ink)
      if (stroke.character == static_cast<int>(c)) own.push_back(stroke);
    drawInk(paper, own, map);
  }
  return paper;
}

}  // namespace shufa::render
