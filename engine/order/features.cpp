// Pair features for the stroke-order model, and the reading-order rule.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "math/mask_box.hpp"
#include "order/order.hpp"

namespace shufa::order {
namespace {

/// What one stroke contributes, in the character's normalized frame.
struct StrokeSummary {
  cv::Rect2d box;
  cv::Point2d centroid, start, end;
  double length = 0, area = 0;
  std::vector<cv::Point2d> polyline;  ///< Skeleton, thinned out for crossing tests.
  int component = 0;
};

struct CharacterFrame {
  cv::Point2d origin;
  double scale = 1;  ///< Longest side of the ink box, in pixels.
  cv::Point2d toUnit(cv::Point2d p) const { return (p - origin) / scale; }
};

/// Each stroke mask's ink box, in pixels: found once, since every feature needs it.
std::vector<cv::Rect> inkBoxes(const std::vector<StrokeShape>& strokes) {
  std::vector<cv::Rect> boxes;
  for (const auto& stroke : strokes) boxes.push_back(math::maskBox(stroke.mask));
  return boxes;
}

CharacterFrame characterFrame(const std::vector<cv::Rect>& ink_boxes) {
  cv::Rect box;
  for (const cv::Rect& b : ink_boxes) {
    if (b.area() > 0) box = box.area() > 0 ? (box | b) : b;
  }
  CharacterFrame frame;
  frame.origin = cv::Point2d(box.x, box.y);
  frame.scale = std::max(1, std::max(box.width, box.height));
  return frame;
}

/// Connected ink of all strokes together; each stroke belongs to the piece holding most of it.
std::vector<int> components(const std::vector<StrokeShape>& strokes,
                            const std::vector<cv::Rect>& ink_boxes, std::vector<cv::Rect>* boxes) {
  cv::Mat ink = cv::Mat::zeros(strokes.front().mask.size(), CV_8U);
  for (size_t i = 0; i < strokes.size(); ++i) {
    ink(ink_boxes[i]).setTo(255, strokes[i].mask(ink_boxes[i]));
  }
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(ink, labels, stats, centroids, 8, CV_32S);
  boxes->assign(count, cv::Rect());
  for (int c = 0; c < count; ++c) {
    (*boxes)[c] =
        cv::Rect(stats.at<int>(c, cv::CC_STAT_LEFT), stats.at<int>(c, cv::CC_STAT_TOP),
                 stats.at<int>(c, cv::CC_STAT_WIDTH), stats.at<int>(c, cv::CC_STAT_HEIGHT));
  }
  std::vector<int> owner;
  for (size_t i = 0; i < strokes.size(); ++i) {
    const StrokeShape& stroke = strokes[i];
    std::vector<int> votes(count, 0);
    const cv::Rect& box = ink_boxes[i];
    for (int y = box.y; y < box.y + box.height; ++y) {
      const int* row = labels.ptr<int>(y);
      const unsigned char* mask = stroke.mask.ptr<unsigned char>(y);
      for (int x = box.x; x < box.x + box.width; ++x) {
        if (mask[x] && row[x] > 0) ++votes[row[x]];
      }
    }
    owner.push_back(static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin()));
  }
  return owner;
}

/// Ink pixel count and the sums of their x and y, within the mask's ink box; whole numbers,
/// so exactly the full-frame moments m00, m10, m01.
cv::Vec3d inkMoments(const cv::Mat& mask, const cv::Rect& box) {
  long long count = 0, sum_x = 0, sum_y = 0;
  for (int y = box.y; y < box.y + box.height; ++y) {
    const unsigned char* row = mask.ptr<unsigned char>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (!row[x]) continue;
      ++count;
      sum_x += x;
      sum_y += y;
    }
  }
  return {static_cast<double>(count), static_cast<double>(sum_x), static_cast<double>(sum_y)};
}

StrokeSummary summarize(const StrokeShape& stroke, const cv::Rect& box,
                        const CharacterFrame& frame) {
  StrokeSummary summary;
  const cv::Point2d tl = frame.toUnit(cv::Point2d(box.x, box.y));
  summary.box = cv::Rect2d(tl.x, tl.y, box.width / frame.scale, box.height / frame.scale);
  const cv::Vec3d moments = inkMoments(stroke.mask, box);
  summary.area = moments[0] / (frame.scale * frame.scale);
  summary.centroid =
      moments[0] > 0 ? frame.toUnit(cv::Point2d(moments[1] / moments[0], moments[2] / moments[0]))
                     : tl;
  if (stroke.skeleton.empty()) {
    summary.start = summary.end = summary.centroid;
    summary.polyline = {summary.centroid};
    return summary;
  }
  summary.start = frame.toUnit(stroke.skeleton.front());
  summary.end = frame.toUnit(stroke.skeleton.back());
  const size_t stride = std::max<size_t>(1, stroke.skeleton.size() / 16);
  for (size_t i = 0; i < stroke.skeleton.size(); i += stride) {
    summary.polyline.push_back(frame.toUnit(stroke.skeleton[i]));
  }
  summary.polyline.push_back(summary.end);
  for (size_t i = 1; i < summary.polyline.size(); ++i) {
    summary.length += cv::norm(summary.polyline[i] - summary.polyline[i - 1]);
  }
  return summary;
}

double cross2(cv::Point2d a, cv::Point2d b) { return a.x * b.y - a.y * b.x; }

/// Where the skeletons cross properly: arc positions (0..1) along a and b, or -1, -1.
std::pair<double, double> crossing(const StrokeSummary& a, const StrokeSummary& b) {
  double along_a = 0;
  for (size_t i = 1; i < a.polyline.size(); ++i) {
    const cv::Point2d p = a.polyline[i - 1], r = a.polyline[i] - p;
    double along_b = 0;
    for (size_t j = 1; j < b.polyline.size(); ++j) {
      const cv::Point2d q = b.polyline[j - 1], s = b.polyline[j] - q;
      const double denominator = cross2(r, s);
      if (std::abs(denominator) > 1e-12) {
        const double t = cross2(q - p, s) / denominator, u = cross2(q - p, r) / denominator;
        if (t >= 0 && t <= 1 && u >= 0 && u <= 1) {
          return {a.length > 0 ? (along_a + t * cv::norm(r)) / a.length : 0,
                  b.length > 0 ? (along_b + u * cv::norm(s)) / b.length : 0};
        }
      }
      along_b += cv::norm(s);
    }
    along_a += cv::norm(r);
  }
  return {-1, -1};
}

double overlap(double a0, double a1, double b0, double b1) {
  const double shortest = std::max(1e-6, std::min(a1 - a0, b1 - b0));
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0)) / shortest;
}

bool contains(const cv::Rect2d& box, cv::Point2d p) {
  return p.x >= box.x && p.x <= box.x + box.width && p.y >= box.y && p.y <= box.y + box.height;
}

void appendStroke(const StrokeSummary& s, const cv::Rect2d& component, std::vector<float>* row) {
  const cv::Point2d chord = s.end - s.start;
  const double chord_length = std::max(1e-6, cv::norm(chord));
  for (double v :
       {s.box.x, s.box.y, s.box.x + s.box.width, s.box.y + s.box.height, s.centroid.x, s.centroid.y,
        s.start.x, s.start.y, s.end.x, s.end.y, chord.x / chord_length, chord.y / chord_length,
        s.length, s.area, component.x, component.y, component.x + component.width / 2}) {
    row->push_back(static_cast<float>(v));
  }
}

/// A box's lower and upper edge along an axis (0: x, 1: y) and its middle.
double lowEdge(const cv::Rect2d& box, int axis) { return axis == 0 ? box.x : box.y; }
double highEdge(const cv::Rect2d& box, int axis) {
  return axis == 0 ? box.x + box.width : box.y + box.height;
}
double middle(const cv::Rect2d& box, int axis) {
  return (lowEdge(box, axis) + highEdge(box, axis)) / 2;
}

/// How a recursive XY cut first separates each pair [a][b]: axis 0 (never), 1 (a vertical
/// line: left | right) or 2 (a horizontal one: top / bottom); side +1 when a lies left of
/// or above b, -1 the other way; depth the level of that cut.
struct CutRelation {
  std::vector<std::vector<float>> axis, side, depth;
  explicit CutRelation(size_t n) : axis(n, std::vector<float>(n, 0)), side(axis), depth(axis) {}
};

/// Boxes may overlap this much (unit frame) across a cut: 好's 女 reaches under its 子.
constexpr double kCutOverlap = 0.03;

/// Records that the cut on axis (0: x, 1: y) at this depth separates before from after.
void markCut(const std::vector<int>& before, const std::vector<int>& after, int axis, int depth,
             CutRelation* relation) {
  for (int a : before) {
    for (int b : after) {
      relation->axis[a][b] = relation->axis[b][a] = static_cast<float>(axis + 1);
      relation->side[a][b] = 1;
      relation->side[b][a] = -1;
      relation->depth[a][b] = relation->depth[b][a] = static_cast<float>(depth);
    }
  }
}

/// Cuts the strokes at the widest gap between their boxes along either axis, then each
/// side again: a character's parts (left | right, top / bottom) come apart before the
/// strokes within them, which is how calligraphers group the writing.
void cutRecursively(const std::vector<int>& strokes, const std::vector<cv::Rect2d>& boxes,
                    int depth, CutRelation* relation, std::vector<std::vector<int>>* parts) {
  if (strokes.size() < 2) return;
  double widest_gap = -kCutOverlap;
  int cut_axis = -1;
  double cut_at = 0;
  for (int axis = 0; axis < 2; ++axis) {
    std::vector<int> sorted = strokes;
    std::sort(sorted.begin(), sorted.end(),
              [&](int a, int b) { return lowEdge(boxes[a], axis) < lowEdge(boxes[b], axis); });
    double reach = highEdge(boxes[sorted[0]], axis);
    for (size_t k = 1; k < sorted.size(); ++k) {
      const double low = lowEdge(boxes[sorted[k]], axis);
      const double gap = low - reach;
      if (gap > widest_gap) {
        widest_gap = gap;
        cut_axis = axis;
        cut_at = (low + reach) / 2;
      }
      reach = std::max(reach, highEdge(boxes[sorted[k]], axis));
    }
  }
  if (cut_axis < 0) return;
  std::vector<int> before, after;
  for (int i : strokes) (middle(boxes[i], cut_axis) < cut_at ? before : after).push_back(i);
  if (before.empty() || after.empty()) return;
  if (relation) markCut(before, after, cut_axis, depth, relation);
  for (const auto* part : {&before, &after}) {
    if (parts && part->size() >= 2) parts->push_back(*part);
    cutRecursively(*part, boxes, depth + 1, relation, parts);
  }
}

CutRelation cutRelation(const std::vector<StrokeSummary>& summary) {
  CutRelation relation(summary.size());
  std::vector<int> all(summary.size());
  std::iota(all.begin(), all.end(), 0);
  std::vector<cv::Rect2d> boxes;
  for (const auto& stroke : summary) boxes.push_back(stroke.box);
  cutRecursively(all, boxes, 0, &relation, nullptr);
  return relation;
}

/// Whether b has a mirror image about a's vertical centre line: a third stroke as far on
/// the other side at about b's height (小's 点 about its 竖钩), for "centre before sides".
bool mirroredAbout(const std::vector<StrokeSummary>& summary, size_t a, size_t b) {
  const cv::Point2d centre = summary[a].centroid, side = summary[b].centroid;
  if (std::abs(side.x - centre.x) < 0.05) return false;
  for (size_t c = 0; c < summary.size(); ++c) {
    if (c == a || c == b) continue;
    const cv::Point2d other = summary[c].centroid;
    if (std::abs(other.x - (2 * centre.x - side.x)) < 0.06 && std::abs(other.y - side.y) < 0.08) {
      return true;
    }
  }
  return false;
}

/// readingOrder over the strokes' ink boxes.
std::vector<int> readingOrderOf(const std::vector<cv::Rect>& boxes, const CharacterFrame& frame) {
  std::vector<int> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  const double row_px = frame.scale / 8;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const int row_a = static_cast<int>(std::floor((boxes[a].y - frame.origin.y) / row_px));
    const int row_b = static_cast<int>(std::floor((boxes[b].y - frame.origin.y) / row_px));
    if (row_a != row_b) return row_a < row_b;
    return boxes[a].x < boxes[b].x;
  });
  return order;
}

/// What both the pair features and the exemplar of a character begin with: each stroke's
/// ink box, summary and connected piece of ink, in the character's frame.
struct Described {
  std::vector<cv::Rect> box;
  CharacterFrame frame;
  std::vector<int> component;
  std::vector<cv::Rect> component_boxes;
  std::vector<StrokeSummary> summary;
};

Described describe(const std::vector<StrokeShape>& strokes) {
  Described d;
  d.box = inkBoxes(strokes);
  d.frame = characterFrame(d.box);
  d.component = components(strokes, d.box, &d.component_boxes);
  for (size_t i = 0; i < strokes.size(); ++i) {
    d.summary.push_back(summarize(strokes[i], d.box[i], d.frame));
  }
  return d;
}

void requireOneMaskFormat(const std::vector<StrokeShape>& strokes) {
  for (const auto& stroke : strokes) {
    if (stroke.mask.type() != CV_8UC1 || stroke.mask.size() != strokes.front().mask.size()) {
      throw OrderError("stroke order: every stroke mask must be CV_8UC1 of one size");
    }
  }
}

Exemplar exemplarFrom(const std::string& character, int fold, const Described& d) {
  Exemplar exemplar;
  exemplar.character = character;
  exemplar.fold = fold;
  for (size_t i = 0; i < d.summary.size(); ++i) {
    const StrokeSummary& summary = d.summary[i];
    exemplar.strokes.push_back({cv::Point2f(summary.start), cv::Point2f(summary.end),
                                cv::Point2f(summary.centroid), cv::Rect2f(summary.box),
                                d.component[i]});
  }
  return exemplar;
}

std::vector<std::vector<std::vector<float>>> featuresOf(const std::vector<StrokeShape>& strokes,
                                                        const Described& d) {
  const size_t n = strokes.size();
  std::vector<std::vector<std::vector<float>>> features(n, std::vector<std::vector<float>>(n));
  if (n < 2) return features;
  const std::vector<cv::Rect>& box = d.box;
  const CharacterFrame& frame = d.frame;
  const std::vector<cv::Rect>& component_boxes = d.component_boxes;
  const std::vector<int>& component = d.component;
  const std::vector<StrokeSummary>& summary = d.summary;
  std::vector<cv::Rect2d> component_unit;
  // Each stroke grown by a pixel, kept only over its box grown alike: beyond it is paper.
  std::vector<cv::Mat> grown;
  std::vector<cv::Rect> grown_box;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  for (size_t i = 0; i < n; ++i) {
    const cv::Rect b = component_boxes[component[i]];
    const cv::Point2d tl = frame.toUnit(cv::Point2d(b.x, b.y));
    component_unit.emplace_back(tl.x, tl.y, b.width / frame.scale, b.height / frame.scale);
    grown_box.push_back(box[i].empty() ? cv::Rect()
                                       : math::grownWithin(box[i], 1, strokes.front().mask.size()));
    cv::Mat dilated;
    if (!grown_box[i].empty()) {
      cv::dilate(strokes[i].mask(grown_box[i]), dilated, kernel, cv::Point(-1, -1), 1,
                 cv::BORDER_CONSTANT, cv::Scalar(0));
    }
    grown.push_back(dilated);
  }
  // Context: where each stroke falls in reading order, and how entangled it is.
  std::vector<double> reading_position(n), crossings(n, 0), touches(n, 0);
  const std::vector<int> reading = readingOrderOf(box, frame);
  for (size_t p = 0; p < n; ++p) reading_position[reading[p]] = static_cast<double>(p) / (n - 1);
  std::vector<std::vector<char>> touching(n, std::vector<char>(n, 0));
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = a + 1; b < n; ++b) {
      // Only where the boxes overlap can the strokes touch.
      const cv::Rect both = grown_box[a] & box[b];
      if (both.area() > 0) {
        cv::Mat common;
        cv::bitwise_and(grown[a](both - grown_box[a].tl()), strokes[b].mask(both), common);
        touching[a][b] = touching[b][a] = cv::countNonZero(common) > 0;
      }
      const bool cross = crossing(summary[a], summary[b]).first >= 0;
      crossings[a] += cross;
      crossings[b] += cross;
      touches[a] += touching[a][b];
      touches[b] += touching[a][b];
    }
  }
  const CutRelation cut = cutRelation(summary);
  std::vector<std::vector<char>> mirrored(n, std::vector<char>(n, 0));
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) mirrored[a][b] = a != b && mirroredAbout(summary, a, b);
  }
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a == b) continue;
      const StrokeSummary &sa = summary[a], &sb = summary[b];
      std::vector<float> row;
      row.reserve(kPairFeatureCount);
      appendStroke(sa, component_unit[a], &row);
      appendStroke(sb, component_unit[b], &row);
      const auto [cross_a, cross_b] = crossing(sa, sb);
      for (double v :
           {sb.centroid.x - sa.centroid.x,
            sb.centroid.y - sa.centroid.y,
            sb.start.x - sa.start.x,
            sb.start.y - sa.start.y,
            sb.box.x - sa.box.x,
            sb.box.y - sa.box.y,
            overlap(sa.box.x, sa.box.x + sa.box.width, sb.box.x, sb.box.x + sb.box.width),
            overlap(sa.box.y, sa.box.y + sa.box.height, sb.box.y, sb.box.y + sb.box.height),
            touching[a][b] ? 1.0 : 0.0,
            cross_a,
            cross_b,
            reading_position[a],
            reading_position[b],
            crossings[a],
            crossings[b],
            touches[a],
            touches[b],
            contains(sa.box, sb.centroid) ? 1.0 : 0.0,
            contains(sb.box, sa.centroid) ? 1.0 : 0.0,
            component[a] == component[b] ? 1.0 : 0.0,
            static_cast<double>(n),
            static_cast<double>(component_boxes.size() - 1),
            mirrored[a][b] ? 1.0 : 0.0,
            mirrored[b][a] ? 1.0 : 0.0,
            static_cast<double>(cut.axis[a][b]),
            static_cast<double>(cut.side[a][b]),
            static_cast<double>(cut.depth[a][b])}) {
        row.push_back(static_cast<float>(v));
      }
      features[a][b] = std::move(row);
    }
  }
  return features;
}

}  // namespace

std::vector<std::vector<std::vector<float>>> pairFeatures(const std::vector<StrokeShape>& strokes) {
  if (strokes.size() < 2) return featuresOf(strokes, {});
  requireOneMaskFormat(strokes);
  return featuresOf(strokes, describe(strokes));
}

ModelInput modelInput(const std::vector<StrokeShape>& strokes) {
  if (strokes.empty()) return {};
  requireOneMaskFormat(strokes);
  const Described d = describe(strokes);
  return {featuresOf(strokes, d), exemplarFrom("", 0, d)};
}

std::vector<std::vector<int>> cutParts(const std::vector<cv::Rect2d>& boxes) {
  std::vector<std::vector<int>> parts;
  std::vector<int> all(boxes.size());
  std::iota(all.begin(), all.end(), 0);
  cutRecursively(all, boxes, 0, nullptr, &parts);
  return parts;
}

Exemplar exemplarOf(const std::string& character, int fold,
                    const std::vector<StrokeShape>& strokes) {
  if (strokes.empty()) return exemplarFrom(character, fold, {});
  return exemplarFrom(character, fold, describe(strokes));
}

std::vector<int> readingOrder(const std::vector<StrokeShape>& strokes) {
  const std::vector<cv::Rect> boxes = inkBoxes(strokes);
  return readingOrderOf(boxes, characterFrame(boxes));
}

}  // namespace shufa::order
