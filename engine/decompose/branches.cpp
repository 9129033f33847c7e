// Strokes the walk left merged at a crossing (木: the 撇 and the 捺 leave the 横 where the
// 竖 crosses it) show as a skeleton that branches. A single written stroke never branches,
// so such a mask is split into the paths that run straight through each junction.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"
#include "math/mask_box.hpp"

namespace shufa::decompose {
namespace {

const std::array<cv::Point, 8> kRing = {
    {{0, -1}, {1, -1}, {1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}}};

bool on(const cv::Mat& image, cv::Point p) {
  return p.x >= 0 && p.y >= 0 && p.x < image.cols && p.y < image.rows &&
         image.at<unsigned char>(p) != 0;
}

/// Zhang-Suen thinning of a 0/255 mask to a one-pixel skeleton (0/1).
cv::Mat thin(const cv::Mat& mask) {
  cv::Mat image;
  cv::copyMakeBorder(mask, image, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  // Only ink can be thinned away: each pass visits the ink left, never the paper.
  std::vector<unsigned char*> ink;
  for (int y = 1; y < image.rows - 1; ++y) {
    unsigned char* row = image.ptr<unsigned char>(y);
    for (int x = 1; x < image.cols - 1; ++x) {
      if (!row[x]) continue;
      row[x] = 1;
      ink.push_back(row + x);
    }
  }
  std::array<std::ptrdiff_t, 8> offset{};
  for (int k = 0; k < 8; ++k) {
    offset[k] = kRing[k].y * static_cast<std::ptrdiff_t>(image.step) + kRing[k].x;
  }
  std::vector<unsigned char*> removable;
  for (bool changed = true; changed;) {
    changed = false;
    for (int pass = 0; pass < 2; ++pass) {
      removable.clear();
      for (unsigned char* pixel : ink) {
        std::array<int, 8> n{};
        int count = 0;
        for (int k = 0; k < 8; ++k) count += n[k] = pixel[offset[k]];
        if (count < 2 || count > 6) continue;
        int transitions = 0;
        for (int k = 0; k < 8; ++k) transitions += !n[k] && n[(k + 1) % 8];
        if (transitions != 1) continue;
        // n[0] north, n[2] east, n[4] south, n[6] west.
        const bool first = pass == 0 ? !(n[0] && n[2] && n[4]) && !(n[2] && n[4] && n[6])
                                     : !(n[0] && n[2] && n[6]) && !(n[0] && n[4] && n[6]);
        if (first) removable.push_back(pixel);
      }
      for (unsigned char* pixel : removable) *pixel = 0;
      if (!removable.empty()) {
        changed = true;
        std::erase_if(ink, [](const unsigned char* pixel) { return *pixel == 0; });
      }
    }
  }
  return image(cv::Rect(1, 1, mask.cols, mask.rows)).clone();
}

/// Crossing number: how many separate runs of skeleton surround p (1 end, 2 line, 3+ junction).
int crossingNumber(const cv::Mat& skeleton, cv::Point p) {
  int transitions = 0;
  for (int k = 0; k < 8; ++k) {
    transitions += !on(skeleton, p + kRing[k]) && on(skeleton, p + kRing[(k + 1) % 8]);
  }
  return transitions;
}

struct SkeletonGraph {
  struct Node {
    std::vector<cv::Point> pixels;
    cv::Point2d centre;
  };
  struct Edge {
    int from = -1, to = -1;
    std::vector<cv::Point> pixels;  ///< From the `from` node's side to the `to` node's.
    bool removed = false;
  };
  std::vector<Node> nodes;
  std::vector<Edge> edges;

  int degree(int node) const {
    int d = 0;
    for (const auto& e : edges) d += !e.removed && ((e.from == node) + (e.to == node));
    return d;
  }
};

/// Disjoint sets of graph nodes, for nodes that turn out to be one junction.
class NodeSets {
 public:
  explicit NodeSets(int count) : parent_(count) {
    for (int i = 0; i < count; ++i) parent_[i] = i;
  }
  int root(int i) {
    while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
    return i;
  }
  void join(int into, int other) { parent_[root(other)] = root(into); }

 private:
  std::vector<int> parent_;
};

/// Moves every node's pixels into its set's root, points edges at roots, and centres each
/// node on its pixels.
void gatherNodes(SkeletonGraph& graph, NodeSets& sets) {
  for (int i = 0; i < static_cast<int>(graph.nodes.size()); ++i) {
    const int r = sets.root(i);
    if (r == i) continue;
    auto& into = graph.nodes[r].pixels;
    into.insert(into.end(), graph.nodes[i].pixels.begin(), graph.nodes[i].pixels.end());
    graph.nodes[i].pixels.clear();
  }
  for (auto& node : graph.nodes) {
    if (node.pixels.empty()) continue;
    cv::Point2d sum(0, 0);
    for (const auto& p : node.pixels) sum += cv::Point2d(p);
    node.centre = sum / static_cast<double>(node.pixels.size());
  }
  for (auto& edge : graph.edges) {
    edge.from = sets.root(edge.from);
    edge.to = sets.root(edge.to);
  }
}

/// Nodes are the ends and junctions of the skeleton (touching junction pixels form one);
/// edges are the runs of line pixels between them.
bool graphOf(const cv::Mat& skeleton, SkeletonGraph& graph) {
  cv::Mat node_pixels = cv::Mat::zeros(skeleton.size(), CV_8U);
  cv::Mat line_pixels = cv::Mat::zeros(skeleton.size(), CV_8U);
  for (int y = 0; y < skeleton.rows; ++y) {
    for (int x = 0; x < skeleton.cols; ++x) {
      const cv::Point p(x, y);
      if (!on(skeleton, p)) continue;
      int neighbours = 0;
      for (const auto& d : kRing) neighbours += on(skeleton, p + d);
      const bool line = crossingNumber(skeleton, p) == 2 && neighbours == 2;
      (line ? line_pixels : node_pixels).at<unsigned char>(p) = 255;
    }
  }
  cv::Mat node_of, edge_of;
  const int nodes = cv::connectedComponents(node_pixels, node_of, 8, CV_32S) - 1;
  const int runs = cv::connectedComponents(line_pixels, edge_of, 8, CV_32S) - 1;
  graph.nodes.assign(nodes, {});
  std::vector<SkeletonGraph::Edge> edges(runs);
  std::vector<std::vector<int>> touching(runs);
  for (int y = 0; y < skeleton.rows; ++y) {
    for (int x = 0; x < skeleton.cols; ++x) {
      const cv::Point p(x, y);
      if (const int node = node_of.at<int>(p); node > 0) graph.nodes[node - 1].pixels.push_back(p);
      const int run = edge_of.at<int>(p);
      if (run == 0) continue;
      edges[run - 1].pixels.push_back(p);
      for (const auto& d : kRing) {
        const cv::Point q = p + d;
        if (q.x < 0 || q.y < 0 || q.x >= skeleton.cols || q.y >= skeleton.rows) continue;
        if (const int node = node_of.at<int>(q); node > 0) touching[run - 1].push_back(node - 1);
      }
    }
  }
  // A run touching three or more nodes is part of one tangled junction with them.
  NodeSets sets(nodes);
  auto root = [&](int i) { return sets.root(i); };
  for (int run = 0; run < runs; ++run) {
    auto& ends = touching[run];
    std::sort(ends.begin(), ends.end());
    ends.erase(std::unique(ends.begin(), ends.end()), ends.end());
    if (ends.size() <= 2) continue;
    for (int end : ends) sets.join(ends.front(), end);
  }
  for (int run = 0; run < runs; ++run) {
    const auto& ends = touching[run];
    if (ends.empty()) continue;  // a closed ring on its own
    if (ends.size() > 2) {
      auto& into = graph.nodes[root(ends.front())].pixels;
      into.insert(into.end(), edges[run].pixels.begin(), edges[run].pixels.end());
      continue;
    }
    edges[run].from = root(ends.front());
    edges[run].to = root(ends.back());
    graph.edges.push_back(std::move(edges[run]));
  }
  gatherNodes(graph, sets);
  // Nodes that touch each other directly are joined by an edge without line pixels.
  for (int y = 0; y < skeleton.rows; ++y) {
    for (int x = 0; x < skeleton.cols; ++x) {
      const int a = node_of.at<int>(y, x);
      if (a == 0) continue;
      for (const auto& d : kRing) {
        const cv::Point q(x + d.x, y + d.y);
        if (q.x < 0 || q.y < 0 || q.x >= skeleton.cols || q.y >= skeleton.rows) continue;
        const int b = node_of.at<int>(q);
        if (b == 0) continue;
        const int from = root(a - 1), to = root(b - 1);
        if (from >= to) continue;
        const bool known = std::any_of(graph.edges.begin(), graph.edges.end(), [&](const auto& e) {
          return e.pixels.empty() && e.from == from && e.to == to;
        });
        if (!known) graph.edges.push_back({from, to, {}});
      }
    }
  }
  return true;
}

/// Drops loops shorter than max_px that start and end at one node: thinning leaves them
/// where a blob of ink had a pinhole-sized gap.
void dropSmallLoops(SkeletonGraph& graph, double max_px) {
  for (auto& edge : graph.edges) {
    if (edge.removed || edge.from != edge.to || edge.pixels.size() >= max_px) continue;
    edge.removed = true;
    auto& into = graph.nodes[edge.from].pixels;
    into.insert(into.end(), edge.pixels.begin(), edge.pixels.end());
  }
}

/// Joins junctions linked by an edge shorter than max_px into one node: thinning splits a
/// crossing of strokes into several junctions a few pixels apart.
void mergeCloseJunctions(SkeletonGraph& graph, double max_px) {
  NodeSets sets(static_cast<int>(graph.nodes.size()));
  for (auto& edge : graph.edges) {
    if (edge.removed || edge.from == edge.to || edge.pixels.size() >= max_px) continue;
    if (graph.degree(edge.from) < 3 || graph.degree(edge.to) < 3) continue;
    const int a = sets.root(edge.from), b = sets.root(edge.to);
    if (a == b) continue;
    sets.join(a, b);
    edge.removed = true;
    auto& into = graph.nodes[a].pixels;
    into.insert(into.end(), edge.pixels.begin(), edge.pixels.end());
  }
  gatherNodes(graph, sets);
  dropSmallLoops(graph, max_px);
}

/// Joins the two edges at every node of degree two into one: thinning leaves such nodes on
/// staircase steps, and a branch is judged by its whole length and direction.
void spliceLineNodes(SkeletonGraph& graph) {
  for (bool changed = true; changed;) {
    changed = false;
    for (int node = 0; node < static_cast<int>(graph.nodes.size()); ++node) {
      std::vector<int> incident;
      for (int e = 0; e < static_cast<int>(graph.edges.size()); ++e) {
        const auto& edge = graph.edges[e];
        if (edge.removed) continue;
        for (int k = 0; k < (edge.from == node) + (edge.to == node); ++k) incident.push_back(e);
      }
      if (incident.size() != 2 || incident[0] == incident[1]) continue;
      SkeletonGraph::Edge& a = graph.edges[incident[0]];
      SkeletonGraph::Edge& b = graph.edges[incident[1]];
      SkeletonGraph::Edge joined;
      joined.from = a.from == node ? a.to : a.from;
      joined.to = b.from == node ? b.to : b.from;
      joined.pixels = a.pixels;
      joined.pixels.insert(joined.pixels.end(), graph.nodes[node].pixels.begin(),
                           graph.nodes[node].pixels.end());
      joined.pixels.insert(joined.pixels.end(), b.pixels.begin(), b.pixels.end());
      a.removed = b.removed = true;
      graph.nodes[node].pixels.clear();
      graph.edges.push_back(std::move(joined));
      changed = true;
    }
  }
}

/// Removes short branches that end freely (the corners of a blunt stroke end thin out into
/// them) until none is left.
void pruneSpurs(SkeletonGraph& graph, double spur_px) {
  for (bool changed = true; changed;) {
    changed = false;
    for (auto& edge : graph.edges) {
      if (edge.removed || edge.pixels.size() >= spur_px) continue;
      const int from_degree = graph.degree(edge.from), to_degree = graph.degree(edge.to);
      const bool from_end = from_degree == 1, to_end = to_degree == 1;
      if ((from_end && to_degree >= 3) || (to_end && from_degree >= 3)) {
        edge.removed = true;
        changed = true;
      }
    }
    spliceLineNodes(graph);
  }
}

/// Direction in which an edge leaves a node: from the node pixel where it attaches towards
/// its pixels within `reach` of that pixel. Measured from the attachment, not the node's
/// centre, because merged junctions and dropped loops stretch a node along one arm (本:
/// along the 撇), which would tilt every other arm towards it.
cv::Point2d leaving(const SkeletonGraph& graph, const SkeletonGraph::Edge& edge, int node,
                    double reach) {
  const SkeletonGraph::Node& at = graph.nodes[node];
  if (edge.pixels.empty()) {
    const int other = edge.from == node ? edge.to : edge.from;
    return graph.nodes[other].centre - at.centre;
  }
  cv::Point2d attach = at.centre;
  double nearest = std::numeric_limits<double>::max();
  for (const auto& q : at.pixels) {
    for (const auto& p : edge.pixels) {
      const double d = cv::norm(cv::Point2d(p - q));
      if (d < nearest) {
        nearest = d;
        attach = cv::Point2d(q);
      }
    }
  }
  cv::Point2d sum(0, 0);
  int count = 0;
  for (const auto& p : edge.pixels) {
    if (cv::norm(cv::Point2d(p) - attach) > reach) continue;
    sum += cv::Point2d(p);
    ++count;
  }
  if (count == 0) {
    for (const auto& p : edge.pixels) sum += cv::Point2d(p);
    count = static_cast<int>(edge.pixels.size());
  }
  return sum / count - attach;
}

}  // namespace

namespace {

std::vector<cv::Mat> splitBranchesInBox(const cv::Mat& mask, const DecomposeParams& params) {
  const cv::Mat skeleton = thin(mask);
  cv::Mat distance;
  cv::distanceTransform(mask, distance, cv::DIST_L2, 3);
  std::vector<float> radii;
  for (int y = 0; y < skeleton.rows; ++y)
    for (int x = 0; x < skeleton.cols; ++x)
      if (skeleton.at<unsigned char>(y, x)) radii.push_back(distance.at<float>(y, x));
  if (radii.size() < 3) return {mask};
  std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
  const double width_px = 2.0 * radii[radii.size() / 2];

  SkeletonGraph graph;
  if (!graphOf(skeleton, graph)) return {mask};
  dropSmallLoops(graph, params.branches.branch_merge_widths * width_px);
  spliceLineNodes(graph);
  pruneSpurs(graph, params.branches.branch_spur_widths * width_px);
  spliceLineNodes(graph);
  mergeCloseJunctions(graph, params.branches.branch_merge_widths * width_px);
  spliceLineNodes(graph);
  const int node_count = static_cast<int>(graph.nodes.size());
  bool branches = false;
  for (int node = 0; node < node_count; ++node) branches = branches || graph.degree(node) >= 3;
  if (!branches) return {mask};

  // At each junction pair the edges that run on most nearly straight.
  const int edge_count = static_cast<int>(graph.edges.size());
  std::map<std::pair<int, int>, int> paired;  // (node, edge) -> the edge it continues into
  for (int node = 0; node < node_count; ++node) {
    std::vector<int> incident;
    for (int e = 0; e < edge_count; ++e) {
      const auto& edge = graph.edges[e];
      if (edge.removed || (edge.from != node && edge.to != node)) continue;
      if (edge.from == edge.to) return {mask};  // a loop: leave it whole
      incident.push_back(e);
    }
    std::vector<cv::Point2d> directions;
    for (int e : incident)
      directions.push_back(
          leaving(graph, graph.edges[e], node, params.branches.branch_reach_widths * width_px));
    std::vector<bool> used(incident.size(), false);
    while (true) {
      double best = params.branches.branch_max_bend_rad;
      int a = -1, b = -1;
      for (size_t i = 0; i < incident.size(); ++i)
        for (size_t j = i + 1; j < incident.size(); ++j) {
          if (used[i] || used[j]) continue;
          const double bend = std::numbers::pi - angleBetween(directions[i], directions[j]);
          if (bend < best || (incident.size() == 2 && a < 0)) {
            best = bend;
            a = static_cast<int>(i);
            b = static_cast<int>(j);
          }
        }
      if (a < 0) break;
      used[a] = used[b] = true;
      paired[{node, incident[a]}] = incident[b];
      paired[{node, incident[b]}] = incident[a];
    }
  }

  // Paths: chains of edges joined through their pairings.
  std::vector<std::vector<int>> paths;
  std::vector<bool> taken(edge_count, false);
  for (int e = 0; e < edge_count; ++e) {
    if (graph.edges[e].removed || taken[e]) continue;
    std::vector<int> path = {e};
    taken[e] = true;
    for (int side : {0, 1}) {
      int current = e;
      int node = side == 0 ? graph.edges[e].to : graph.edges[e].from;
      while (true) {
        auto it = paired.find({node, current});
        if (it == paired.end() || taken[it->second]) break;
        current = it->second;
        taken[current] = true;
        path.push_back(current);
        const auto& edge = graph.edges[current];
        node = edge.from == node ? edge.to : edge.from;
      }
    }
    paths.push_back(path);
  }
  if (paths.size() < 2) return {mask};

  // Each ink pixel goes to its nearest path, and also to any other path whose skeleton
  // passes within half a stroke width (the overlap where they cross).
  std::vector<cv::Mat> distances;
  for (const auto& path : paths) {
    cv::Mat drawn(mask.size(), CV_8U, cv::Scalar(255));
    for (int e : path) {
      const auto& edge = graph.edges[e];
      for (const auto& p : edge.pixels) drawn.at<unsigned char>(p) = 0;
      for (int node : {edge.from, edge.to})
        for (const auto& p : graph.nodes[node].pixels) drawn.at<unsigned char>(p) = 0;
    }
    cv::Mat d;
    cv::distanceTransform(drawn, d, cv::DIST_L2, 3);
    distances.push_back(d);
  }
  std::vector<cv::Mat> masks(paths.size());
  for (auto& m : masks) m = cv::Mat::zeros(mask.size(), CV_8U);
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      float nearest = 1e9f;
      for (const auto& d : distances) nearest = std::min(nearest, d.at<float>(y, x));
      for (size_t k = 0; k < paths.size(); ++k) {
        const float d = distances[k].at<float>(y, x);
        if (d <= nearest + 0.5f || d <= 0.5 * width_px) masks[k].at<unsigned char>(y, x) = 255;
      }
    }
  }
  return masks;
}

}  // namespace

std::vector<cv::Mat> splitBranches(const cv::Mat& mask, const DecomposeParams& params) {
  // The stroke's own box (with a pixel of paper round it) is all the work needs.
  const cv::Rect box = math::maskBox(mask);
  if (box.empty()) return {mask};
  const cv::Rect padded = math::grownWithin(box, 1, mask.size());
  std::vector<cv::Mat> parts = splitBranchesInBox(mask(padded).clone(), params);
  if (parts.size() == 1) return {mask};
  for (cv::Mat& part : parts) {
    cv::Mat whole = cv::Mat::zeros(mask.size(), CV_8U);
    part.copyTo(whole(padded));
    part = whole;
  }
  return parts;
}

}  // namespace shufa::decompose
