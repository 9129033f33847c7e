// The bridge method: concave corners from the contour's own turning, paired globally by
// a Hungarian assignment that favours bridges continuing both edges straight (the idea of
// Make Me a Hanzi's extractor, here on pixel contours), then walked as in the paper.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"
#include "math/assignment.hpp"

namespace shufa::decompose {
namespace {

struct CornerGeometry {
  cv::Point2d point;
  cv::Point2d incoming;  ///< Direction of the contour arriving at the corner.
  cv::Point2d outgoing;  ///< Direction of the contour leaving it.
};

CornerGeometry geometryOf(const ContourIndex& at, const std::vector<Contour>& contours,
                          int baseline) {
  const cv::Point2d p(contourPoint(contours, at));
  const cv::Point2d before(contourPoint(contours, at, -baseline));
  const cv::Point2d after(contourPoint(contours, at, baseline));
  return {p, p - before, after - p};
}

double squaredTurn(cv::Point2d a, cv::Point2d b) {
  const double t = signedTurn(a, b);
  return t * t;
}

// Fraction of the segment's samples that fall on ink.
double inkFraction(cv::Point2d a, cv::Point2d b, const cv::Mat& binary) {
  const int samples = std::max(2, static_cast<int>(std::ceil(cv::norm(b - a))) + 1);
  int on_ink = 0;
  for (int s = 0; s < samples; ++s) {
    const cv::Point2d p = a + (b - a) * (s / static_cast<double>(samples - 1));
    const cv::Point q(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
    on_ink += q.x >= 0 && q.y >= 0 && q.x < binary.cols && q.y < binary.rows &&
              binary.at<unsigned char>(q) != 0;
  }
  return on_ink / static_cast<double>(samples);
}

constexpr double kImpossible = -1e6;

bool isBridged(const std::vector<int>& match, int corner) {
  const int n = static_cast<int>(match.size());
  return match[corner] >= 0 && match[corner] < n;
}

// Y junctions: three pieces meet where a lone corner sits close to both corners of a bridge
// on the same contour (the right side of 永, where 撇 ends and 捺 begins on the vertical).
// One bridge closes only one of the three pieces; the junction needs all three sides.
std::vector<std::array<int, 3>> findYJunctions(const std::vector<int>& match,
                                               const std::vector<ContourIndex>& corners,
                                               const std::vector<CornerGeometry>& geometry,
                                               const std::vector<std::vector<double>>& score,
                                               const DecomposeParams& params) {
  const int n = static_cast<int>(corners.size());
  std::vector<std::array<int, 3>> junctions;
  std::vector<bool> taken(n, false);
  auto acceptable = [&](int a, int b) {
    return std::max(score[a][b], score[b][a]) > params.bridges.bridge_min_score &&
           cv::norm(geometry[a].point - geometry[b].point) <= params.bridges.y_junction_max_side_px;
  };
  for (int lone = 0; lone < n; ++lone) {
    if (isBridged(match, lone)) continue;
    for (int v = 0; v < n; ++v) {
      if (v == lone || !isBridged(match, v)) continue;
      const int w = match[v];
      if (w == lone || taken[v] || taken[w]) continue;
      const int contour = corners[lone].contour;
      if (corners[v].contour != contour || corners[w].contour != contour) continue;
      if (!acceptable(lone, v) || !acceptable(lone, w)) continue;
      junctions.push_back({lone, v, w});
      taken[lone] = taken[v] = taken[w] = true;
      break;
    }
  }
  return junctions;
}

}  // namespace

std::vector<CornerCandidate> findConcaveCorners(const std::vector<Contour>& contours,
                                                const DecomposeParams& params) {
  std::vector<CornerCandidate> corners;
  const int k = params.bridges.corner_baseline_px;
  for (int c = 0; c < static_cast<int>(contours.size()); ++c) {
    const Contour& contour = contours[c];
    const int n = static_cast<int>(contour.points.size());
    if (n < 4 * k) continue;
    std::vector<double> turn(n);
    for (int i = 0; i < n; ++i) {
      const CornerGeometry g = geometryOf({c, i}, contours, k);
      turn[i] = signedTurn(g.incoming, g.outgoing);
    }
    for (int i = 0; i < n; ++i) {
      if (turn[i] > -params.bridges.corner_min_turn_rad) continue;
      // The sharpest point of the turn; on a plateau the first.
      bool is_peak = true;
      for (int d = 1; d <= k && is_peak; ++d) {
        is_peak = turn[i] <= turn[(i + d) % n] && turn[i] < turn[(i - d + n) % n];
      }
      if (!is_peak) continue;
      CornerCandidate corner;
      corner.at = {c, i};
      corner.position = contour.points[i];
      corner.response = -turn[i];
      const CornerGeometry g = geometryOf({c, i}, contours, k);
      corner.tangent_end_previous = g.point + g.incoming;
      corner.tangent_end_following = g.point - g.outgoing;
      corner.is_cross_corner = true;
      corners.push_back(corner);
    }
  }
  return corners;
}

namespace {

/// The formula's view of every pair of corners, shared by bridgeCandidates and matchBridges.
struct BridgeScoring {
  std::vector<CornerGeometry> geometry;
  /// directed[i][j]: the bridge read from i to j; score[i][j] (n x 2n, the last n columns
  /// the choice of no bridge) the better reading of the pair as the assignment sees it.
  std::vector<std::vector<double>> directed, score;
  std::vector<BridgeCandidate> candidates;
};

/// The numbers the learned check reads for a pair the formula would bridge (see
/// docs/algorithms.md, "Learned check").
BridgeFeatures pairFeatures(int i, int j, const BridgeScoring& s,
                            const std::vector<double>& weakness,
                            const std::vector<double>& sharpness,
                            const std::vector<ContourIndex>& corners,
                            const std::vector<Contour>& contours, const cv::Mat& binary,
                            double stroke_width_px, const DecomposeParams& params) {
  const auto& geometry = s.geometry;
  const int n = static_cast<int>(corners.size());
  BridgeFeatures f{};
  int k = 0;
  auto reading = [&](int a, int b) {
    const cv::Point2d bridge = geometry[b].point - geometry[a].point;
    const double sides = signedTurn(geometry[a].incoming, geometry[b].outgoing);
    const bool closing =
        std::abs(sides) > std::numbers::pi - params.bridges.bridge_closing_tolerance_rad;
    const double across = signedTurn(geometry[a].incoming, bridge) - std::numbers::pi / 2;
    const double back = signedTurn(bridge, geometry[b].outgoing) - std::numbers::pi / 2;
    f[k++] = static_cast<float>(squaredTurn(geometry[a].incoming, bridge));
    f[k++] = static_cast<float>(squaredTurn(bridge, geometry[b].outgoing));
    f[k++] = closing;
    f[k++] = static_cast<float>(closing ? across * across + back * back : 0);
    f[k++] = static_cast<float>(std::abs(sides));
    f[k++] = static_cast<float>(s.directed[a][b] <= kImpossible / 2 ? -10 : s.directed[a][b]);
  };
  reading(i, j);
  reading(j, i);
  const double length = cv::norm(geometry[j].point - geometry[i].point);
  const double here = std::max(s.score[i][j], s.score[j][i]);
  f[k++] = static_cast<float>(length / 14);
  f[k++] = static_cast<float>(length / stroke_width_px);
  f[k++] = static_cast<float>(weakness[i] + weakness[j]);
  f[k++] = static_cast<float>(std::max(weakness[i], weakness[j]));
  f[k++] = static_cast<float>(std::min(sharpness[i], sharpness[j]));
  f[k++] = static_cast<float>(std::max(sharpness[i], sharpness[j]));
  f[k++] = static_cast<float>(inkFraction(geometry[i].point, geometry[j].point, binary));
  const bool same_contour = corners[i].contour == corners[j].contour;
  f[k++] = same_contour;
  f[k++] = static_cast<float>(contours[corners[i].contour].is_hole +
                              contours[corners[j].contour].is_hole);
  double gap = 50;  // corners on different contours: far apart along the outline
  if (same_contour) {
    const int m = static_cast<int>(contours[corners[i].contour].points.size());
    const int d = std::abs(corners[i].index - corners[j].index);
    gap = std::min(d, m - d) / stroke_width_px;
  }
  f[k++] = static_cast<float>(gap);
  f[k++] = static_cast<float>(stroke_width_px);
  f[k++] = static_cast<float>(here);
  // How the pair stands against each corner's other options.
  auto competition = [&](int a, int b) {
    int better = 0;
    double best_other = -10;
    for (int o = 0; o < n; ++o) {
      if (o == a || o == b) continue;
      const double v = std::max(s.score[a][o], s.score[o][a]);
      better += v > here;
      if (v > kImpossible / 2) best_other = std::max(best_other, v);
    }
    return std::pair<double, double>(std::min(better, 5), best_other - here);
  };
  const auto ci = competition(i, j), cj = competition(j, i);
  f[k++] = static_cast<float>(std::min(ci.first, cj.first));
  f[k++] = static_cast<float>(std::max(ci.first, cj.first));
  f[k++] = static_cast<float>(std::max(ci.second, cj.second));
  f[k++] = static_cast<float>(std::min(ci.second, cj.second));
  const cv::Point2d bridge = geometry[j].point - geometry[i].point;
  f[k++] = static_cast<float>(signedTurn(geometry[i].incoming, bridge));
  f[k++] = static_cast<float>(signedTurn(bridge, geometry[j].outgoing));
  int crowd = 0;
  for (int o = 0; o < n; ++o) {
    if (o == i || o == j) continue;
    crowd += cv::norm(geometry[o].point - geometry[i].point) < 8 ||
             cv::norm(geometry[o].point - geometry[j].point) < 8;
  }
  f[k++] = static_cast<float>(crowd);
  return f;
}

/// with_candidates: also list the candidates and their features (the check's input).
BridgeScoring scoreBridges(const std::vector<ContourIndex>& corners,
                           const std::vector<Contour>& contours, const cv::Mat& binary,
                           const DecomposeParams& params, bool with_candidates) {
  const int n = static_cast<int>(corners.size());
  BridgeScoring s;
  for (const auto& at : corners)
    s.geometry.push_back(geometryOf(at, contours, params.bridges.direction_baseline_px));
  const auto& geometry = s.geometry;

  // A corner the contour barely turns at (a fold's shoulder, a stroke's swelling) is seldom
  // where strokes meet: each of its bridges pays for how far it falls short of a sharp one.
  std::vector<double> weakness(n, 0), sharpness(n, 0);
  for (int i = 0; i < n; ++i) {
    const CornerGeometry g = geometryOf(corners[i], contours, params.bridges.corner_baseline_px);
    sharpness[i] = std::abs(signedTurn(g.incoming, g.outgoing));
    weakness[i] = params.bridges.bridge_weak_corner_penalty *
                  std::max(0.0, params.bridges.bridge_weak_turn_rad - sharpness[i]);
  }
  // directed[i][j]: a bridge i -> j that carries on straight from the edge arriving at i and
  // lands in line with the edge leaving j, short, and through ink.
  s.directed.assign(n, std::vector<double>(n, kImpossible));
  auto& directed = s.directed;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const cv::Point2d bridge = geometry[j].point - geometry[i].point;
      const double length = cv::norm(bridge);
      if (length < 1 || length > params.bridges.bridge_max_distance_px) continue;
      if (inkFraction(geometry[i].point, geometry[j].point, binary) < params.bridges.bridge_min_ink)
        continue;
      const double cost =
          length / params.bridges.bridge_distance_scale_px + weakness[i] + weakness[j];
      directed[i][j] = -(squaredTurn(geometry[i].incoming, bridge) +
                         squaredTurn(bridge, geometry[j].outgoing) + cost);
      // Or the bridge closes a stroke that ends here: the edge arriving at i and the one
      // leaving j are the stroke's two sides, and the bridge turns square across its end
      // (the 撇 of 木 leaving under the 横).
      if (std::abs(signedTurn(geometry[i].incoming, geometry[j].outgoing)) >
          std::numbers::pi - params.bridges.bridge_closing_tolerance_rad) {
        const double across = signedTurn(geometry[i].incoming, bridge) - std::numbers::pi / 2;
        const double back = signedTurn(bridge, geometry[j].outgoing) - std::numbers::pi / 2;
        directed[i][j] = std::max(directed[i][j], -(params.bridges.bridge_closing_cost +
                                                    across * across + back * back + cost));
      }
    }
  }
  // A bridge is good in either direction; the reverse reading pays a little.
  s.score.assign(n, std::vector<double>(2 * n, kImpossible));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      s.score[i][j] =
          std::max(directed[i][j], directed[j][i] - params.bridges.bridge_reversal_penalty);
    }
    s.score[i][n + i] = params.bridges.bridge_min_score;  // no bridge from this corner
  }
  if (!with_candidates) return s;
  // Only pairs the formula would take over leaving both corners alone can be chosen. Corners
  // lie on contours, so the width is above 0.
  const double stroke_width_px = meanStrokeWidth(binary, contours);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (std::max(s.score[i][j], s.score[j][i]) <= params.bridges.bridge_min_score) continue;
      BridgeCandidate candidate;
      candidate.first = i;
      candidate.second = j;
      candidate.first_point = geometry[i].point;
      candidate.second_point = geometry[j].point;
      candidate.features = pairFeatures(i, j, s, weakness, sharpness, corners, contours, binary,
                                        stroke_width_px, params);
      s.candidates.push_back(candidate);
    }
  }
  return s;
}

}  // namespace

std::vector<BridgeCandidate> bridgeCandidates(const std::vector<ContourIndex>& corners,
                                              const std::vector<Contour>& contours,
                                              const cv::Mat& binary,
                                              const DecomposeParams& params) {
  return scoreBridges(corners, contours, binary, params, true).candidates;
}

LinkTable matchBridges(const std::vector<ContourIndex>& corners,
                       const std::vector<Contour>& contours, const cv::Mat& binary,
                       const DecomposeParams& params) {
  const int n = static_cast<int>(corners.size());
  LinkTable table;
  table.partners.assign(n, {});
  if (n < 2) return table;
  const bool checked = params.bridges.bridge_min_probability > 0;
  BridgeScoring scoring = scoreBridges(corners, contours, binary, params, checked);
  const auto& geometry = scoring.geometry;
  auto& score = scoring.score;
  // The learned check vetoes the pairs it doubts (trained on ground-truth strokes).
  if (checked && params.bridges.bridge_model_fold >= shippedBridgeTrees().folds()) {
    throw DecomposeError("bridge_model_fold " + std::to_string(params.bridges.bridge_model_fold) +
                         ": the bridge check has " + std::to_string(shippedBridgeTrees().folds()) +
                         " folds");
  }
  if (checked) {
    for (const auto& candidate : scoring.candidates) {
      if (bridgeProbability(candidate.features, params.bridges.bridge_model_fold) <
          params.bridges.bridge_min_probability) {
        score[candidate.first][candidate.second] = kImpossible;
        score[candidate.second][candidate.first] = kImpossible;
      }
    }
  }
  std::vector<int> match = math::maximizeAssignment(score);
  // A three-cycle of bridges would cut out a sliver of ink between three corners: keep its
  // best bridge only, and let the third corner go (it may be a join, see cutJoins).
  for (int i = 0; i < n; ++i) {
    const int j = match[i];
    if (j < 0 || j >= n) continue;
    const int k = match[j];
    if (k < 0 || k >= n || k == i || match[k] != i) continue;
    const std::array<std::pair<int, int>, 3> sides = {{{i, j}, {j, k}, {k, i}}};
    auto pairScore = [&](std::pair<int, int> e) {
      return std::max(score[e.first][e.second], score[e.second][e.first]);
    };
    const auto best = *std::max_element(
        sides.begin(), sides.end(), [&](auto a, auto b) { return pairScore(a) < pairScore(b); });
    for (int corner : {i, j, k}) match[corner] = -1;
    match[best.first] = best.second;
    match[best.second] = best.first;
  }

  const std::vector<std::array<int, 3>> junctions =
      findYJunctions(match, corners, geometry, score, params);
  for (const auto& junction : junctions) {
    for (int corner : junction) match[corner] = -1;
  }

  std::vector<std::vector<int>> neighbours(n);
  for (int i = 0; i < n; ++i) {
    const int j = match[i];
    if (j < 0 || j >= n || score[i][j] <= kImpossible / 2) continue;
    for (auto [a, b] : {std::pair{i, j}, std::pair{j, i}}) {
      if (std::find(neighbours[a].begin(), neighbours[a].end(), b) == neighbours[a].end()) {
        neighbours[a].push_back(b);
      }
    }
    if (!(match[j] == i && j < i)) table.links.push_back({i, j, "bridge"});
  }
  // Arriving at a corner, the walk takes the bridge the assignment read from it, else the
  // one that turns least from its heading.
  for (int i = 0; i < n; ++i) {
    auto& options = neighbours[i];
    auto turn = [&](int t) {
      if (t == match[i]) return -1.0;
      return std::abs(signedTurn(geometry[i].incoming, geometry[t].point - geometry[i].point));
    };
    std::sort(options.begin(), options.end(), [&](int a, int b) { return turn(a) < turn(b); });
    table.partners[i] = options;
  }
  // The walk closes each piece that meets at a Y junction: arriving at one of its corners it
  // crosses back to the corner where the piece it came along began, the one before along
  // the contour.
  for (auto junction : junctions) {
    std::sort(junction.begin(), junction.end(),
              [&](int a, int b) { return corners[a].index < corners[b].index; });
    for (int m = 0; m < 3; ++m) {
      const int here = junction[m], before = junction[(m + 2) % 3];
      table.partners[here] = {before, junction[(m + 1) % 3]};
      table.links.push_back({std::min(here, before), std::max(here, before), "bridge"});
    }
  }
  return table;
}

namespace {

enum Axis { kRight, kDown, kLeft, kUp, kSlanted };

/// The axis a direction runs along, or kSlanted when it is off every axis by more than
/// tolerance.
Axis axisOf(cv::Point2d d, double tolerance_rad) {
  const double angle = std::atan2(d.y, d.x);  // y down: pi/2 is down
  for (Axis axis : {kRight, kDown, kLeft, kUp}) {
    if (std::abs(std::remainder(angle - static_cast<double>(axis) * std::numbers::pi / 2,
                                2 * std::numbers::pi)) <= tolerance_rad) {
      return axis;
    }
  }
  return kSlanted;
}

/// Where a ray from `from` along `direction` leaves the ink: the contour point nearest its
/// last ink sample, if within max_length.
std::optional<ContourIndex> rayExit(cv::Point2d from, cv::Point2d direction,
                                    const std::vector<Contour>& contours, const cv::Mat& binary,
                                    double max_length) {
  direction /= std::max(1e-9, cv::norm(direction));
  cv::Point2d last = from;
  double travelled = 0.5;
  for (; travelled <= max_length; travelled += 0.5) {
    const cv::Point2d p = from + direction * travelled;
    const cv::Point q(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
    if (q.x < 0 || q.y < 0 || q.x >= binary.cols || q.y >= binary.rows ||
        binary.at<unsigned char>(q) == 0) {
      break;
    }
    last = p;
  }
  if (travelled > max_length || cv::norm(last - from) < 2) return std::nullopt;
  std::optional<ContourIndex> nearest;
  double best = 2.25;  // within 1.5 px
  for (int c = 0; c < static_cast<int>(contours.size()); ++c) {
    for (int i = 0; i < static_cast<int>(contours[c].points.size()); ++i) {
      const cv::Point2d d = cv::Point2d(contours[c].points[i]) - last;
      if (d.dot(d) < best) {
        best = d.dot(d);
        nearest = ContourIndex{c, i};
      }
    }
  }
  return nearest;
}

}  // namespace

void cutJoins(std::vector<ContourIndex>& corners, LinkTable& table,
              const std::vector<Contour>& contours, const cv::Mat& binary,
              const DecomposeParams& params) {
  const size_t original = corners.size();
  for (size_t k = 0; k < original; ++k) {
    if (!table.partners[k].empty()) continue;
    const CornerGeometry g = geometryOf(corners[k], contours, params.bridges.direction_baseline_px);
    // The two arms of ink meeting at the corner run back along the incoming edge and on
    // along the outgoing one.
    const Axis arm_in = axisOf(-g.incoming, params.bridges.join_axis_tolerance_rad);
    const Axis arm_out = axisOf(g.outgoing, params.bridges.join_axis_tolerance_rad);
    if (arm_in == kSlanted || arm_out == kSlanted || (arm_in + arm_out) % 2 == 0) continue;
    const bool has_right = arm_in == kRight || arm_out == kRight;
    const bool has_down = arm_in == kDown || arm_out == kDown;
    const bool on_hole = contours[corners[k].contour].is_hole;
    // Arms right and down (the top left of 口, 厂) meet at a join; arms left and down are a
    // fold (横折); the bottom corners of an enclosure are joins.
    bool join = (has_right && has_down) || (on_hole && !has_down);
    // An enclosure's └ stands upright; 女's folded 撇点 on its hole leans.
    if (join && on_hole && has_right) {
      join = axisOf(-g.incoming, params.bridges.join_enclosure_tolerance_rad) != kSlanted &&
             axisOf(g.outgoing, params.bridges.join_enclosure_tolerance_rad) != kSlanted;
    }
    if (!join) continue;
    std::optional<ContourIndex> best;
    double best_length = 1e9;
    for (cv::Point2d direction : {g.incoming, -g.outgoing}) {
      const auto exit =
          rayExit(g.point, direction, contours, binary, params.bridges.join_max_cut_px);
      if (!exit) continue;
      const double length = cv::norm(cv::Point2d(contourPoint(contours, *exit)) - g.point);
      if (length < best_length) {
        best_length = length;
        best = exit;
      }
    }
    if (!best || std::find(corners.begin(), corners.end(), *best) != corners.end()) continue;
    const int far = static_cast<int>(corners.size());
    corners.push_back(*best);
    table.partners[k] = {far};
    table.partners.push_back({static_cast<int>(k)});
    table.links.push_back({static_cast<int>(k), far, "join"});
  }
}

}  // namespace shufa::decompose
