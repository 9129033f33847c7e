// Stroke decomposition, the paper's 13 steps (II-C-3), as a link table and a traversal.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <utility>

#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

// Steps 5-8: the slope comparison of Eq. 1, made directional so that a line and its
// reverse are told apart: how far the cut cp_j -> target turns from the contour's
// direction into cp_j (L_j^previous continued), in radians.
double turnAngle(int j, int target, const std::vector<ContourIndex>& corners,
                 const std::vector<Contour>& contours, int neighbour_px) {
  const cv::Point2d here = cv::Point2d(contourPoint(contours, corners[j]));
  const cv::Point2d before = cv::Point2d(contourPoint(contours, corners[j], -neighbour_px));
  return std::abs(
      signedTurn(here - before, cv::Point2d(contourPoint(contours, corners[target])) - here));
}

// The assignment of a partner to every corner of the group, no corner its own partner and
// none chosen twice, that turns least in total. result[i] partners group[i].
std::vector<int> straightAheadDerangement(const std::vector<int>& group,
                                          const std::vector<ContourIndex>& corners,
                                          const std::vector<Contour>& contours, int neighbour_px) {
  std::vector<int> order(group.size()), best;
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  double best_cost = std::numeric_limits<double>::infinity();
  do {
    double cost = 0;
    bool fixed_point = false;
    for (size_t i = 0; i < order.size() && !fixed_point; ++i) {
      fixed_point = order[i] == static_cast<int>(i);
      if (!fixed_point)
        cost += turnAngle(group[i], group[order[i]], corners, contours, neighbour_px);
    }
    if (!fixed_point && cost < best_cost) {
      best_cost = cost;
      best.clear();
      for (int o : order) best.push_back(group[o]);
    }
  } while (std::next_permutation(order.begin(), order.end()));
  return best;
}

double distance2(int a, int b, const std::vector<ContourIndex>& corners,
                 const std::vector<Contour>& contours) {
  const cv::Point2d d = cv::Point2d(contourPoint(contours, corners[a])) -
                        cv::Point2d(contourPoint(contours, corners[b]));
  return d.dot(d);
}

// Three corners near cp_j are often a crossing whose fourth corner lies just beyond the
// radius from cp_j but within it from another member: take that one in.
std::vector<int> completeTriple(const std::vector<int>& chi, const std::vector<bool>& remaining,
                                const std::vector<ContourIndex>& corners,
                                const std::vector<Contour>& contours, double radius2) {
  std::vector<int> extra;
  for (int k = 0; k < static_cast<int>(corners.size()); ++k) {
    if (!remaining[k] || std::find(chi.begin(), chi.end(), k) != chi.end()) continue;
    for (int member : chi) {
      if (distance2(k, member, corners, contours) <= radius2) {
        extra.push_back(k);
        break;
      }
    }
  }
  if (extra.size() != 1) return chi;
  std::vector<int> grown = chi;
  grown.push_back(extra.front());
  std::sort(grown.begin(), grown.end());
  return grown;
}

std::pair<int, int> closestPair(const std::vector<int>& group,
                                const std::vector<ContourIndex>& corners,
                                const std::vector<Contour>& contours) {
  std::pair<int, int> best{group[0], group[1]};
  double best_d2 = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < group.size(); ++i) {
    for (size_t k = i + 1; k < group.size(); ++k) {
      const double d2 = distance2(group[i], group[k], corners, contours);
      if (d2 < best_d2) {
        best_d2 = d2;
        best = {group[i], group[k]};
      }
    }
  }
  return best;
}

void addLink(LinkTable& table, int from, int to, const char* rule) {
  table.partners[from] = {to};
  table.links.push_back({from, to, rule});
}

}  // namespace

LinkTable linkCrossCorners(const std::vector<ContourIndex>& cross_corners,
                           const std::vector<Contour>& contours, const DecomposeParams& params) {
  const int count = static_cast<int>(cross_corners.size());
  LinkTable table;
  table.partners.assign(count, {});
  std::vector<bool> remaining(count, true);
  const double radius2 = params.paper.adjacent_radius_px * params.paper.adjacent_radius_px;

  for (int j = 0; j < count; ++j) {
    while (remaining[j]) {
      // Step 3: chi = cp_j and every remaining cross-corner within the radius, by index.
      std::vector<int> chi;
      const cv::Point2d here = cv::Point2d(contourPoint(contours, cross_corners[j]));
      for (int k = 0; k < count; ++k) {
        if (!remaining[k]) continue;
        const cv::Point2d d = cv::Point2d(contourPoint(contours, cross_corners[k])) - here;
        if (k == j || d.dot(d) <= radius2) chi.push_back(k);
      }
      if (chi.size() == 3) chi = completeTriple(chi, remaining, cross_corners, contours, radius2);
      const int size = static_cast<int>(chi.size());
      if (size == 1) {
        // Open in the paper: a lone cross-corner has nothing to cut to; it is dropped.
        remaining[j] = false;
      } else if (size == 2) {
        // Case 3: cut between the two.
        addLink(table, chi[0], chi[1], "pair");
        addLink(table, chi[1], chi[0], "pair");
        remaining[chi[0]] = remaining[chi[1]] = false;
      } else if (size > 4) {
        // Case 2: cut between the smallest and largest index. Both leave the group, as in
        // case 3, so that each corner keeps a single cut (see docs/algorithms.md).
        addLink(table, chi.front(), chi.back(), "extremes");
        addLink(table, chi.back(), chi.front(), "extremes");
        remaining[chi.front()] = remaining[chi.back()] = false;
      } else if (size == 3) {
        // Open in the paper: a T junction with a third, stray corner. Cut the narrowest
        // neck (the closest pair) and leave the third for a later group.
        const auto [a, b] = closestPair(chi, cross_corners, contours);
        addLink(table, a, b, "closest");
        addLink(table, b, a, "closest");
        remaining[a] = remaining[b] = false;
        if (j != a && j != b) remaining[j] = false;
      } else {
        // Size 4 (steps 5-9): each corner is linked to the one most nearly straight ahead
        // of it, under the constraint that no two corners link to the same one (Table I:
        // every corner is some corner's connectable point exactly once).
        const std::vector<int> partner =
            straightAheadDerangement(chi, cross_corners, contours, params.paper.slope_neighbour_px);
        for (size_t i = 0; i < chi.size(); ++i) addLink(table, chi[i], partner[i], "slope");
        for (int k : chi) remaining[k] = false;
      }
    }
  }
  return table;
}

std::vector<std::vector<cv::Point>> traceStrokeContours(
    const std::vector<Contour>& contours, const std::vector<ContourIndex>& cross_corners,
    const LinkTable& table) {
  // corner_at[c][i] = cross-corner number at contour c, point i, or -1.
  std::vector<std::vector<int>> corner_at(contours.size());
  std::vector<std::vector<bool>> used(contours.size());
  size_t total_points = 0;
  for (size_t c = 0; c < contours.size(); ++c) {
    corner_at[c].assign(contours[c].points.size(), -1);
    used[c].assign(contours[c].points.size(), false);
    total_points += contours[c].points.size();
  }
  for (size_t k = 0; k < cross_corners.size(); ++k) {
    corner_at[cross_corners[k].contour][cross_corners[k].index] = static_cast<int>(k);
  }
  auto is_linked_corner = [&](const ContourIndex& at) {
    const int k = corner_at[at.contour][at.index];
    return k >= 0 && !table.partners[k].empty();
  };
  auto next = [&](ContourIndex at) {
    at.index = (at.index + 1) % static_cast<int>(contours[at.contour].points.size());
    return at;
  };
  // Steps 2/10: the next walk starts at the rightmost point no stroke holds yet.
  auto rightmost_unused = [&]() -> std::optional<ContourIndex> {
    std::optional<ContourIndex> best;
    for (size_t c = 0; c < contours.size(); ++c) {
      for (size_t i = 0; i < contours[c].points.size(); ++i) {
        const ContourIndex at{static_cast<int>(c), static_cast<int>(i)};
        if (used[c][i] || is_linked_corner(at)) continue;
        const cv::Point p = contours[c].points[i];
        if (!best) {
          best = at;
          continue;
        }
        const cv::Point q = contourPoint(contours, *best);
        if (p.x > q.x || (p.x == q.x && p.y < q.y)) best = at;
      }
    }
    return best;
  };

  // The first cut from this corner not yet walked whose far side is still free; failing
  // that the first not yet walked; failing that the first.
  std::set<std::pair<int, int>> walked_cuts;
  auto choosePartner = [&](int corner) {
    const auto& options = table.partners[corner];
    int chosen = -1;
    for (int pass = 0; pass < 2 && chosen < 0; ++pass) {
      for (int t : options) {
        if (walked_cuts.count({corner, t})) continue;
        const ContourIndex after = next(cross_corners[t]);
        if (pass == 0 && used[after.contour][after.index]) continue;
        chosen = t;
        break;
      }
    }
    if (chosen < 0) chosen = options.front();
    walked_cuts.insert({corner, chosen});
    return chosen;
  };

  std::vector<std::vector<cv::Point>> strokes;
  while (const auto start = rightmost_unused()) {
    std::vector<cv::Point> loop;
    ContourIndex at = *start;
    // Linked cross-corners are shared by the strokes that meet there; every other contour
    // point belongs to exactly one stroke, which bounds the walk.
    for (size_t steps = 0; steps <= 2 * total_points + cross_corners.size(); ++steps) {
      loop.push_back(contourPoint(contours, at));
      const int corner = corner_at[at.contour][at.index];
      if (corner >= 0 && !table.partners[corner].empty()) {
        // Steps 10/13: arriving at a cross-corner, cut straight across to its partner and
        // carry on along the partner's contour.
        at = cross_corners[choosePartner(corner)];
        loop.push_back(contourPoint(contours, at));
      } else {
        used[at.contour][at.index] = true;
      }
      at = next(at);
      if (at == *start) break;
      if (used[at.contour][at.index] && !is_linked_corner(at)) break;
    }
    // A walk that goes round counter-clockwise encloses a hole, not ink.
    if (signedArea2(loop) > 0) strokes.push_back(std::move(loop));
  }
  return strokes;
}

}  // namespace shufa::decompose
