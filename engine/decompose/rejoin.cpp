// A stroke crossed by another can leave the walk in two pieces, one on each side of the
// crossing stroke (木: the 横 bridged straight across cuts its 竖 in two). A written stroke
// runs on straight through a crossing, so two pieces that meet the same stroke from
// opposite sides in one line are joined again.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"
#include "math/mask_box.hpp"

namespace shufa::decompose {
namespace {

/// Closer than this (in stroke widths) the two pieces touch: not a crossing between them.
constexpr double kMinContactGapWidths = 0.3;
constexpr double kMinEndGapWidths = 0.5;
/// A joined piece runs on at both its ends at most.
constexpr int kMaxJoinsPerPiece = 2;

/// Where two pieces may run on into each other: a point on each, and the unit direction in
/// which each piece runs into its point (zero for a piece too small to say: a stroke's head).
struct RunOn {
  int a = 0, b = 0;
  cv::Point2d at_a, at_b;
  cv::Point2d into_a, into_b;
};

cv::Point toPixel(cv::Point2d p) {
  return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))};
}

cv::Point2d unit(cv::Point2d v) {
  const double length = cv::norm(v);
  return length > 1e-9 ? v / length : cv::Point2d(0, 0);
}

/// Share of the pixels strictly between a and b that are set in mask.
double shareOn(const cv::Mat& mask, cv::Point2d a, cv::Point2d b) {
  const int steps = std::max(2, static_cast<int>(std::ceil(cv::norm(b - a))));
  int on = 0, total = 0;
  for (int i = 1; i < steps; ++i) {
    const cv::Point q = toPixel(a + (b - a) * (static_cast<double>(i) / steps));
    if (q.x < 0 || q.y < 0 || q.x >= mask.cols || q.y >= mask.rows) continue;
    ++total;
    on += mask.at<unsigned char>(q) != 0;
  }
  return total > 0 ? static_cast<double>(on) / total : 0;
}

/// The centroid of a's pixels next to c (c_grown: c dilated by a pixel), if they touch.
bool contactCentroid(const cv::Mat& a, const cv::Rect& box_a, const cv::Mat& c_grown,
                     const cv::Rect& box_c, cv::Point2d& centre) {
  const cv::Rect roi = box_a & box_c;
  if (roi.empty()) return false;
  const cv::Moments m = cv::moments(a(roi) & c_grown(roi), true);
  if (m.m00 <= 0) return false;
  centre = cv::Point2d(m.m10 / m.m00 + roi.x, m.m01 / m.m00 + roi.y);
  return true;
}

/// The way a piece runs into `at`: from its ink between inner_px and outer_px of the point.
/// Zero when too little of it lies there.
cv::Point2d runningInto(const cv::Mat& mask, const cv::Rect& box, cv::Point2d at, double inner_px,
                        double outer_px) {
  cv::Point2d sum(0, 0);
  int count = 0;
  for (int y = box.y; y < box.y + box.height; ++y) {
    const unsigned char* row = mask.ptr<unsigned char>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (!row[x]) continue;
      const double d2 = (x - at.x) * (x - at.x) + (y - at.y) * (y - at.y);
      if (d2 < inner_px * inner_px || d2 > outer_px * outer_px) continue;
      sum += cv::Point2d(x, y);
      ++count;
    }
  }
  return count < 3 ? cv::Point2d(0, 0) : unit(at - sum / count);
}

/// Pairs of pieces that touch a third one, with their contacts.
std::vector<RunOn> contactRunOns(const std::vector<StrokePiece>& pieces, double width_px,
                                 const DecomposeParams& params) {
  const int n = static_cast<int>(pieces.size());
  std::vector<cv::Rect> boxes(n), grown_boxes(n);
  std::vector<cv::Mat> grown(n);
  for (int k = 0; k < n; ++k) {
    boxes[k] = math::maskBox(pieces[k].mask);
    grown_boxes[k] = math::grownWithin(boxes[k], 1, pieces.front().mask.size());
    cv::dilate(pieces[k].mask, grown[k], cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  }
  std::vector<RunOn> found;
  for (int c = 0; c < n; ++c) {
    std::vector<int> touching;
    std::vector<cv::Point2d> contacts, into;
    for (int a = 0; a < n; ++a) {
      cv::Point2d centre;
      if (a != c && contactCentroid(pieces[a].mask, boxes[a], grown[c], grown_boxes[c], centre)) {
        touching.push_back(a);
        contacts.push_back(centre);
        into.push_back(runningInto(pieces[a].mask, boxes[a], centre, width_px,
                                   params.bridges.rejoin_reach_widths * width_px));
      }
    }
    for (size_t i = 0; i < touching.size(); ++i) {
      for (size_t j = i + 1; j < touching.size(); ++j) {
        if (cv::norm(contacts[j] - contacts[i]) < kMinContactGapWidths * width_px) continue;
        found.push_back({touching[i], touching[j], contacts[i], contacts[j], into[i], into[j]});
      }
    }
  }
  return found;
}

/// The point reach_px along the polyline from its front (or its far end).
cv::Point2d alongFromFront(const std::vector<cv::Point2d>& line, double reach_px) {
  double travelled = 0;
  for (size_t i = 1; i < line.size(); ++i) {
    travelled += cv::norm(line[i] - line[i - 1]);
    if (travelled >= reach_px) return line[i];
  }
  return line.back();
}

/// Pairs of scan-line skeleton ends of different pieces, facing each other or not.
std::vector<RunOn> endRunOns(const std::vector<StrokePiece>& pieces, double width_px,
                             const DecomposeParams& params) {
  struct End {
    int piece;
    cv::Point2d at, into;
  };
  const double reach_px = 0.5 * (1 + params.bridges.rejoin_reach_widths) * width_px;
  std::vector<End> ends;
  for (size_t k = 0; k < pieces.size(); ++k) {
    std::vector<cv::Point2d> line =
        scanSkeleton(pieces[k].mask, params.paper.skeleton_rho_threshold);
    if (line.size() < 2) continue;
    for (int side = 0; side < 2; ++side) {
      if (side == 1) std::reverse(line.begin(), line.end());
      const cv::Point2d into = unit(line.front() - alongFromFront(line, reach_px));
      if (into != cv::Point2d(0, 0)) ends.push_back({static_cast<int>(k), line.front(), into});
    }
  }
  std::vector<RunOn> found;
  for (size_t i = 0; i < ends.size(); ++i) {
    for (size_t j = i + 1; j < ends.size(); ++j) {
      if (ends[i].piece == ends[j].piece) continue;
      if (cv::norm(ends[j].at - ends[i].at) < kMinEndGapWidths * width_px) continue;
      found.push_back(
          {ends[i].piece, ends[j].piece, ends[i].at, ends[j].at, ends[i].into, ends[j].into});
    }
  }
  return found;
}

/// How far the two pieces turn away from running on into each other (radians: each piece
/// against the gap plus the two against each other, each at most max_turn_rad); none when
/// they do not run on.
std::optional<double> runOnTurn(const RunOn& run, const std::vector<StrokePiece>& pieces,
                                const cv::Mat& binary, double width_px, double max_turn_rad,
                                const DecomposeParams& params) {
  const cv::Point2d gap = run.at_b - run.at_a;
  if (cv::norm(gap) > params.bridges.rejoin_max_gap_widths * width_px) return std::nullopt;
  const bool small_a = run.into_a == cv::Point2d(0, 0), small_b = run.into_b == cv::Point2d(0, 0);
  if (small_a && small_b) return std::nullopt;
  const double turn_a = small_a ? 0 : angleBetween(run.into_a, gap);
  const double turn_b = small_b ? 0 : angleBetween(run.into_b, -gap);
  const double bend =
      small_a || small_b ? std::max(turn_a, turn_b) : angleBetween(run.into_a, -run.into_b);
  if (std::max({turn_a, turn_b, bend}) > max_turn_rad) return std::nullopt;
  // Through ink, and across a stroke that is neither of the two.
  if (shareOn(binary, run.at_a, run.at_b) < params.bridges.bridge_min_ink) return std::nullopt;
  cv::Mat others = cv::Mat::zeros(binary.size(), CV_8U);
  for (size_t k = 0; k < pieces.size(); ++k) {
    if (static_cast<int>(k) != run.a && static_cast<int>(k) != run.b) others |= pieces[k].mask;
  }
  others &= ~(pieces[run.a].mask | pieces[run.b].mask);
  if (shareOn(others, run.at_a, run.at_b) < params.bridges.rejoin_min_crossed) return std::nullopt;
  return turn_a + turn_b + bend;
}

/// Joins the straightest run-ons first; each piece runs on at its two ends at most. Joined
/// pieces whose skeleton branches are split again (splitBranches).
void joinRunOns(std::vector<StrokePiece>& pieces, const std::vector<RunOn>& runs,
                const cv::Mat& binary, double width_px, double max_turn_rad,
                const DecomposeParams& params) {
  std::vector<std::pair<double, const RunOn*>> ranked;
  for (const RunOn& run : runs) {
    if (const auto turn = runOnTurn(run, pieces, binary, width_px, max_turn_rad, params)) {
      ranked.emplace_back(*turn, &run);
    }
  }
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  const int n = static_cast<int>(pieces.size());
  std::vector<int> group(n), joins(n, 0);
  for (int k = 0; k < n; ++k) group[k] = k;
  const auto root = [&](int k) {
    while (group[k] != k) k = group[k] = group[group[k]];
    return k;
  };
  for (const auto& [turn, run] : ranked) {
    const int into = root(run->a), other = root(run->b);
    if (into == other || joins[run->a] >= kMaxJoinsPerPiece || joins[run->b] >= kMaxJoinsPerPiece)
      continue;
    ++joins[run->a];
    ++joins[run->b];
    cv::Mat band = cv::Mat::zeros(binary.size(), CV_8U);
    cv::line(band, toPixel(run->at_a), toPixel(run->at_b), cv::Scalar(255),
             std::max(1, static_cast<int>(std::lround(width_px))));
    pieces[into].mask |= pieces[other].mask | (band & binary);
    group[other] = into;
  }
  std::vector<StrokePiece> kept;
  for (int k = 0; k < n; ++k) {
    if (root(k) != k) continue;
    if (joins[k] == 0) {
      kept.push_back(std::move(pieces[k]));
      continue;
    }
    // A joined stroke can now show the junction its pieces hid: 禾's lower 竖 and 撇 leave
    // the crossing together, and only with the 竖 above does the skeleton branch.
    if (params.branches.split_branches) {
      const std::vector<cv::Mat> parts = splitBranches(pieces[k].mask, params);
      if (parts.size() > 1) {
        for (const cv::Mat& part : parts) {
          std::vector<cv::Point> outline = largestOutline(part);
          if (!outline.empty()) kept.push_back({std::move(outline), part});
        }
        continue;
      }
    }
    pieces[k].outline = largestOutline(pieces[k].mask);
    kept.push_back(std::move(pieces[k]));
  }
  pieces = std::move(kept);
}

}  // namespace

void rejoinCrossedStrokes(std::vector<StrokePiece>& pieces, const cv::Mat& binary,
                          double stroke_width_px, const DecomposeParams& params) {
  if (stroke_width_px <= 0 || pieces.size() < 3) return;
  joinRunOns(pieces, contactRunOns(pieces, stroke_width_px, params), binary, stroke_width_px,
             params.bridges.rejoin_contact_max_turn_rad, params);
  if (pieces.size() < 3) return;
  joinRunOns(pieces, endRunOns(pieces, stroke_width_px, params), binary, stroke_width_px,
             params.bridges.rejoin_end_max_turn_rad, params);
}

}  // namespace shufa::decompose
