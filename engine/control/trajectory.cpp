// Board strokes (Eq. 6-7 made well defined) and the tool path that writes them.
#include "control/plan.hpp"

#include <algorithm>
#include <cmath>

#include "core/polyline.hpp"

namespace shufa::control {
namespace {

constexpr double kTiny = 1e-9;
// No board is larger, no job longer: beyond these a plan is refused before it is sampled.
constexpr double kMaxBoard_mm = 5000;
constexpr size_t kMaxWaypoints = 2'000'000;

/// Cumulative arc length of a polyline, as fractions of its length (0 .. 1).
std::vector<double> arcFractions(const std::vector<cv::Point2d>& points) {
  std::vector<double> fractions = core::arcLengths(points);
  const double total = fractions.empty() ? 0 : fractions.back();
  for (size_t i = 0; i < fractions.size(); ++i) {
    fractions[i] = total > kTiny ? fractions[i] / total
                                 : static_cast<double>(i) / std::max<size_t>(1, points.size() - 1);
  }
  return fractions;
}

/// A profile (one value per polyline point) read at an arc-length fraction.
double profileAt(const std::vector<double>& values, const std::vector<double>& fractions,
                 double fraction) {
  if (values.size() == 1) return values.front();
  const auto upper = std::lower_bound(fractions.begin(), fractions.end(), fraction);
  if (upper == fractions.begin()) return values.front();
  if (upper == fractions.end()) return values.back();
  const size_t i = static_cast<size_t>(upper - fractions.begin());
  const double span = fractions[i] - fractions[i - 1];
  const double t = span > kTiny ? (fraction - fractions[i - 1]) / span : 0;
  return values[i - 1] + t * (values[i] - values[i - 1]);
}

/// Scale and leftover for one axis of Eq. 6 (see mapStyleStroke).
std::pair<double, double> axisMapping(double style_sum, double style_chord, double detected,
                                      double chord_scale) {
  if (style_chord > kTiny && std::abs(style_sum) >= 0.25 * style_chord) {
    return {detected / style_sum, 0};
  }
  return {chord_scale, detected - chord_scale * style_sum};
}

std::string strokeName(int character, int stroke) {
  return "character " + std::to_string(character + 1) + " stroke " + std::to_string(stroke + 1);
}

/// The stroke's written width (mm) at each of its board points.
std::vector<double> widthsMm(const StrokeInput& input, const std::vector<double>& style_width,
                             const std::vector<cv::Point2d>& points, const CellMapping& cell,
                             bool width_from_input) {
  const std::vector<double> at = arcFractions(points);
  std::vector<double> widths;
  const bool from_input = !input.width_px.empty() &&
                          input.width_px.size() == input.skeleton_px.size() &&
                          (width_from_input || style_width.empty());
  if (from_input) {
    const auto skeleton_at = arcFractions(input.skeleton_px);
    for (double f : at)
      widths.push_back(profileAt(input.width_px, skeleton_at, f) * cell.mm_per_px);
  } else if (!style_width.empty()) {
    std::vector<double> style_at(style_width.size());
    for (size_t i = 0; i < style_at.size(); ++i) {
      style_at[i] = static_cast<double>(i) / std::max<size_t>(1, style_at.size() - 1);
    }
    for (double f : at) widths.push_back(profileAt(style_width, style_at, f) * cell.character_mm);
  }
  return widths;
}

/// Points of a centripetal Catmull-Rom spline through `points`, `per_span` per span.
std::vector<cv::Point2d> catmullRom(const std::vector<cv::Point2d>& points, int per_span) {
  if (points.size() < 3) return points;
  std::vector<cv::Point2d> out;
  const auto knot = [](const cv::Point2d& a, const cv::Point2d& b) {
    return std::max(std::sqrt(cv::norm(b - a)), 1e-6);
  };
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const cv::Point2d p1 = points[i], p2 = points[i + 1];
    const cv::Point2d p0 = i > 0 ? points[i - 1] : p1 * 2 - p2;
    const cv::Point2d p3 = i + 2 < points.size() ? points[i + 2] : p2 * 2 - p1;
    const double t01 = knot(p0, p1), t12 = knot(p1, p2), t23 = knot(p2, p3);
    // Barry-Goldman tangents of the centripetal spline: no cusps or self-loops in a span.
    const cv::Point2d m1 = (p1 - p0) / t01 - (p2 - p0) / (t01 + t12) + (p2 - p1) / t12;
    const cv::Point2d m2 = (p2 - p1) / t12 - (p3 - p1) / (t12 + t23) + (p3 - p2) / t23;
    for (int k = 0; k < per_span; ++k) {
      const double t = static_cast<double>(k) / per_span, t2 = t * t, t3 = t2 * t;
      out.push_back((2 * t3 - 3 * t2 + 1) * p1 + (t3 - 2 * t2 + t) * t12 * m1 +
                    (-2 * t3 + 3 * t2) * p2 + (t3 - t2) * t12 * m2);
    }
  }
  out.push_back(points.back());
  return out;
}

/// Evenly spaced points no farther apart than `step` along a polyline, ends kept.
std::vector<double> resampleFractions(const std::vector<cv::Point2d>& polyline, double step) {
  const double length = core::polylineLength(polyline);
  if (!(length / step < kMaxWaypoints))
    throw PlanError("a stroke would need more than 2 million moves");
  const int count = std::max(1, static_cast<int>(std::ceil(length / step)));
  std::vector<double> fractions;
  for (int k = 0; k <= count; ++k) fractions.push_back(static_cast<double>(k) / count);
  return fractions;
}

cv::Point2d pointAtFraction(const std::vector<cv::Point2d>& polyline,
                            const std::vector<double>& fractions, double fraction) {
  std::vector<double> xs, ys;
  for (const auto& p : polyline) {
    xs.push_back(p.x);
    ys.push_back(p.y);
  }
  return {profileAt(xs, fractions, fraction), profileAt(ys, fractions, fraction)};
}

Waypoint waypointAt(const cv::Point2d& board_mm, double height_mm, int character, int stroke) {
  Waypoint w;
  w.board_mm = board_mm;
  w.height_mm = height_mm;
  w.pen_down = height_mm <= 0;
  w.character = character;
  w.stroke = stroke;
  return w;
}

/// Appends the straight move from the last waypoint to (to, height), `step` apart.
void appendLine(std::vector<Waypoint>& path, cv::Point2d to, double height_mm, double step,
                int character, int stroke) {
  const Waypoint from = path.back();
  const double lateral = cv::norm(to - from.board_mm);
  const double distance = std::hypot(lateral, height_mm - from.height_mm);
  if (!(distance / step < kMaxWaypoints) || path.size() + distance / step > kMaxWaypoints) {
    throw PlanError("the job would need more than 2 million moves");
  }
  const int count = static_cast<int>(std::ceil(distance / step));
  for (int k = 1; k <= count; ++k) {
    const double t = static_cast<double>(k) / count;
    path.push_back(waypointAt(from.board_mm + (to - from.board_mm) * t,
                              from.height_mm + (height_mm - from.height_mm) * t, character,
                              stroke));
  }
}

/// Appends the written stroke, pressed to its depths, from its first point on.
void appendStroke(std::vector<Waypoint>& path, const BoardStroke& stroke, double step) {
  const std::vector<cv::Point2d> smooth = catmullRom(stroke.points_mm, 8);
  const std::vector<double> smooth_at = arcFractions(smooth);
  const std::vector<double> depth_at = arcFractions(stroke.points_mm);
  for (double f : resampleFractions(smooth, step)) {
    if (f == 0) continue;
    const double depth = profileAt(stroke.depth_mm, depth_at, f);
    path.push_back(
        waypointAt(pointAtFraction(smooth, smooth_at, f), -depth, stroke.character, stroke.stroke));
  }
}

}  // namespace

cv::Point2d cellCorner(const Layout& layout, int index) {
  const double pitch = layout.cell_mm + layout.gap_mm;
  return layout.first_cell_mm +
         (layout.column ? cv::Point2d(0, index * pitch) : cv::Point2d(index * pitch, 0));
}

CellMapping cellMapping(const cv::Rect2d& box_px, int index, const Layout& layout) {
  CellMapping mapping;
  mapping.cell_centre_mm =
      cellCorner(layout, index) + cv::Point2d(layout.cell_mm / 2, layout.cell_mm / 2);
  mapping.box_centre_px = {box_px.x + box_px.width / 2, box_px.y + box_px.height / 2};
  const double side_px = std::max({box_px.width, box_px.height, 1.0});
  mapping.character_mm = layout.cell_mm * (1 - 2 * layout.margin_ratio);
  mapping.mm_per_px = mapping.character_mm / side_px;
  return mapping;
}

Eigen::Vector3d Board::pointAt(const cv::Point2d& board_mm, double height_mm) const {
  return origin_mm + right.normalized() * board_mm.x + down.normalized() * board_mm.y -
         intoBoard() * height_mm;
}

std::vector<cv::Point2d> mapStyleStroke(const std::vector<cv::Point2d>& style_points,
                                        const cv::Point2d& start, const cv::Point2d& end,
                                        double character_extent, double gamma, double phi) {
  if (style_points.size() < 2) throw PlanError("a style stroke needs at least 2 points");
  const cv::Point2d sum = style_points.back() - style_points.front();
  const double chord = cv::norm(sum);
  const cv::Point2d detected = end - start;
  const double chord_scale = chord > kTiny ? cv::norm(detected) / chord : character_extent;
  const auto [scale_x, left_x] = axisMapping(sum.x, chord, detected.x, chord_scale);
  const auto [scale_y, left_y] = axisMapping(sum.y, chord, detected.y, chord_scale);
  const std::vector<double> at = arcFractions(style_points);
  std::vector<cv::Point2d> mapped;
  for (size_t i = 0; i < style_points.size(); ++i) {
    const cv::Point2d delta = style_points[i] - style_points.front();
    mapped.push_back(start + cv::Point2d(gamma * (scale_x * delta.x + at[i] * left_x),
                                         phi * (scale_y * delta.y + at[i] * left_y)));
  }
  return mapped;
}

std::vector<cv::Point2d> mapStyleStrokeAnchored(const std::vector<cv::Point2d>& style_points,
                                                const std::vector<cv::Point2d>& skeleton,
                                                int anchors, double character_extent, double gamma,
                                                double phi) {
  if (anchors < 1 || anchors > 64) throw PlanError("style anchors must be 1 to 64");
  if (skeleton.empty()) throw PlanError("a stroke needs a skeleton");
  if (anchors == 1 || style_points.size() < 3 || skeleton.size() < 3) {
    return mapStyleStroke(style_points, skeleton.front(), skeleton.back(), character_extent, gamma,
                          phi);
  }
  const std::vector<double> style_at = arcFractions(style_points);
  const std::vector<double> skeleton_at = arcFractions(skeleton);
  // Each piece keeps the style's own points inside it and gains its cut points at the ends.
  std::vector<cv::Point2d> mapped;
  for (int k = 0; k < anchors; ++k) {
    const double from = static_cast<double>(k) / anchors, to = static_cast<double>(k + 1) / anchors;
    std::vector<cv::Point2d> piece = {pointAtFraction(style_points, style_at, from)};
    for (size_t i = 0; i < style_points.size(); ++i)
      if (style_at[i] > from + kTiny && style_at[i] < to - kTiny) piece.push_back(style_points[i]);
    piece.push_back(pointAtFraction(style_points, style_at, to));
    const auto part =
        mapStyleStroke(piece, pointAtFraction(skeleton, skeleton_at, from),
                       pointAtFraction(skeleton, skeleton_at, to), character_extent, gamma, phi);
    mapped.insert(mapped.end(), part.begin() + (k == 0 ? 0 : 1), part.end());
  }
  return mapped;
}

std::vector<BoardStroke> boardStrokes(const std::vector<CharacterInput>& characters,
                                      const style::Style& style, const Pen& pen,
                                      const PlanParams& params) {
  std::vector<BoardStroke> strokes;
  for (size_t c = 0; c < characters.size(); ++c) {
    const CellMapping cell = cellMapping(characters[c].box_px, static_cast<int>(c), params.layout);
    for (size_t s = 0; s < characters[c].strokes.size(); ++s) {
      const StrokeInput& input = characters[c].strokes[s];
      const std::string name = strokeName(static_cast<int>(c), static_cast<int>(s));
      if (input.skeleton_px.empty()) throw PlanError(name + " has no skeleton");
      BoardStroke out{static_cast<int>(c), static_cast<int>(s), input.type, {}, {}, {}};
      std::vector<double> style_width;
      if (input.type.empty()) {
        for (const auto& p : input.skeleton_px) out.points_mm.push_back(cell.toBoard(p));
      } else {
        const auto written = style::strokeFor(style, input.type);
        if (!written) {
          throw PlanError(name + ": style " + style.name + " cannot write type " + input.type);
        }
        std::vector<cv::Point2d> skeleton_mm;
        for (const auto& p : input.skeleton_px) skeleton_mm.push_back(cell.toBoard(p));
        out.points_mm = mapStyleStrokeAnchored(written->points, skeleton_mm, params.style_anchors,
                                               cell.character_mm, params.gamma, params.phi);
        style_width = written->width;
      }
      for (const auto& p : out.points_mm) {
        if (!(std::abs(p.x) <= kMaxBoard_mm && std::abs(p.y) <= kMaxBoard_mm)) {
          throw PlanError(name + " lands outside any board (" + std::to_string(p.x) + ", " +
                          std::to_string(p.y) + ") mm: check the layout, gamma and phi");
        }
      }
      for (double width :
           widthsMm(input, style_width, out.points_mm, cell, params.width_from_input)) {
        out.depth_mm.push_back(depthForWidth(pen, width));
      }
      if (out.depth_mm.empty()) out.depth_mm.assign(out.points_mm.size(), pen.depth_mm);
      for (double depth : out.depth_mm) out.width_mm.push_back(widthForDepth(pen, depth));
      strokes.push_back(std::move(out));
    }
  }
  return strokes;
}

std::vector<Waypoint> toolPath(const std::vector<BoardStroke>& strokes, const Pen& pen,
                               const PlanParams& params) {
  if (!(params.sample_mm > 0) || !(params.travel_sample_mm > 0)) {
    throw PlanError("sample_mm and travel_sample_mm must be positive");
  }
  std::vector<Waypoint> path;
  if (strokes.empty()) return path;
  const double approach_height = pen.lift_mm + params.approach_mm;
  path.push_back(waypointAt(strokes.front().points_mm.front(), approach_height, -1, -1));
  for (size_t index = 0; index < strokes.size(); ++index) {
    const BoardStroke& stroke = strokes[index];
    appendLine(path, stroke.points_mm.front(), pen.lift_mm, params.travel_sample_mm, -1, -1);
    const size_t first = path.size();
    appendLine(path, stroke.points_mm.front(), -stroke.depth_mm.front(), params.sample_mm,
               stroke.character, stroke.stroke);
    appendStroke(path, stroke, params.sample_mm);
    appendLine(path, path.back().board_mm, pen.lift_mm, params.sample_mm, stroke.character,
               stroke.stroke);
    for (size_t i = first; i < path.size(); ++i) path[i].job_stroke = static_cast<int>(index);
  }
  appendLine(path, path.back().board_mm, approach_height, params.travel_sample_mm, -1, -1);
  return path;
}

}  // namespace shufa::control
