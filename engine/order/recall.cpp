// Recall of characters whose order is known: the votes of exemplars that share strokes with
// the query in the same places (a radical, a component), which the order model adds to its
// trees' log-odds.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "order/order.hpp"

namespace shufa::order {
namespace {

/// A part's weight against a whole character's sharing as many strokes.
constexpr double kPartWeight = 16.0;
/// A character matched stroke for stroke, both ways, is that character (a served model
/// recalls its own training characters): its vote outweighs the parts of all others.
/// Held out, no other character ever matches so (top 3,500), so it changes no figure there.
constexpr double kCompleteMatchWeight = 1000.0;

inline float squared(cv::Point2f v) { return v.x * v.x + v.y * v.y; }

/// The largest of the squared distances between the starts, the ends and the centroids:
/// squared, so that the many comparisons need no square root.
inline float squaredDistance(const Exemplar::Stroke& a, const Exemplar::Stroke& b) {
  return std::max(squared(a.centroid - b.centroid),
                  std::max(squared(a.start - b.start), squared(a.end - b.end)));
}

/// Whether the writing ranks in [first, last) are all different.
bool distinct(std::vector<int>::const_iterator first, std::vector<int>::const_iterator last) {
  std::vector<int> ranks(first, last);
  std::sort(ranks.begin(), ranks.end());
  return std::adjacent_find(ranks.begin(), ranks.end()) == ranks.end();
}

using Matrix = std::vector<std::vector<double>>;

Matrix squareMatrix(size_t n) { return Matrix(n, std::vector<double>(n, 0)); }

/// Whether every stroke of a query part has a stroke of the exemplar part within the part
/// match distance, each its own: match[a] is then the writing rank of query stroke a's
/// nearest. Most candidates fail on an early stroke, so it stops at the first without one.
bool matchOneToOne(const std::vector<Exemplar::Stroke>& query,
                   const std::vector<Exemplar::Stroke>& exemplar, std::vector<int>* match) {
  constexpr float kLimit = static_cast<float>(kRecallPartMatchDistance);
  match->assign(query.size(), -1);
  for (size_t a = 0; a < query.size(); ++a) {
    float nearest = kLimit * kLimit;
    for (size_t t = 0; t < exemplar.size(); ++t) {
      // The centroids alone rule out most candidates cheaply.
      const cv::Point2f gap = query[a].centroid - exemplar[t].centroid;
      if (std::abs(gap.x) >= kLimit || std::abs(gap.y) >= kLimit) continue;
      const float d = squaredDistance(query[a], exemplar[t]);
      if (d < nearest) {
        nearest = d;
        (*match)[a] = static_cast<int>(t);
      }
    }
    if ((*match)[a] < 0) return false;
    for (size_t earlier = 0; earlier < a; ++earlier) {
      if ((*match)[earlier] == (*match)[a]) return false;
    }
  }
  return true;
}

cv::Point2f meanCentroid(const std::vector<Exemplar::Stroke>& strokes) {
  cv::Point2f sum(0, 0);
  for (const auto& stroke : strokes) sum += stroke.centroid;
  return strokes.empty() ? sum : sum / static_cast<float>(strokes.size());
}

/// The strokes of each connected piece of ink that holds two or more but not all of them,
/// indices ascending.
std::vector<std::vector<int>> inkPieces(const std::vector<Exemplar::Stroke>& strokes) {
  std::map<int, std::vector<int>> by_piece;
  for (size_t i = 0; i < strokes.size(); ++i) {
    if (strokes[i].ink_piece >= 0) by_piece[strokes[i].ink_piece].push_back(static_cast<int>(i));
  }
  std::vector<std::vector<int>> pieces;
  for (auto& [piece, members] : by_piece) {
    if (members.size() >= 2 && members.size() < strokes.size()) pieces.push_back(members);
  }
  return pieces;
}

/// The pieces recall compares: the XY cut's pieces, the connected pieces of ink (字's 子,
/// which no straight cut frees from 宀) and the whole, when of two or more strokes. Stroke
/// indices ascend within each piece (the cut keeps the order it is given).
std::vector<std::vector<int>> piecesOf(const std::vector<Exemplar::Stroke>& strokes) {
  std::vector<cv::Rect2d> boxes;
  for (const auto& stroke : strokes) boxes.push_back(stroke.box);
  std::vector<std::vector<int>> pieces = cutParts(boxes);
  for (auto& piece : inkPieces(strokes)) {
    if (std::find(pieces.begin(), pieces.end(), piece) == pieces.end()) {
      pieces.push_back(std::move(piece));
    }
  }
  if (strokes.size() >= 2) {
    std::vector<int> whole(strokes.size());
    std::iota(whole.begin(), whole.end(), 0);
    pieces.push_back(std::move(whole));
  }
  return pieces;
}

void recallParts(const Exemplar& query, const ExemplarIndex& index,
                 const std::string& skip_character, PairRecall* recall) {
  std::vector<int> match;
  for (const auto& part : piecesOf(query.strokes)) {
    const std::vector<Exemplar::Stroke> shape = inPartFrame(query.strokes, part);
    const double weight = kPartWeight * std::pow(static_cast<double>(part.size()), 3);
    // Strokes matched one to one move the mean centroid by less than the match distance.
    const cv::Point2f mean = meanCentroid(shape);
    const auto& candidates = index.partsOf(part.size());
    const auto first = std::lower_bound(
        candidates.begin(), candidates.end(), mean.x - kRecallPartMatchDistance,
        [](const ExemplarIndex::Part& p, double x) { return p.mean_centroid.x < x; });
    for (auto it = first; it != candidates.end(); ++it) {
      const auto& candidate = *it;
      if (candidate.mean_centroid.x > mean.x + kRecallPartMatchDistance) break;
      if (std::abs(candidate.mean_centroid.y - mean.y) > kRecallPartMatchDistance) continue;
      const Exemplar& exemplar = index.exemplars()[candidate.exemplar];
      if (!skip_character.empty() && exemplar.character == skip_character) continue;
      if (!matchOneToOne(shape, candidate.shape, &match)) continue;
      auto& weight_first = recall->weight_first[exemplar.fold];
      for (size_t i = 0; i < part.size(); ++i) {
        for (size_t j = 0; j < part.size(); ++j) {
          if (match[i] < match[j]) weight_first[part[i]][part[j]] += weight;
        }
      }
    }
  }
}

}  // namespace

std::vector<Exemplar::Stroke> inPartFrame(const std::vector<Exemplar::Stroke>& strokes,
                                          const std::vector<int>& part) {
  cv::Rect2f box;
  for (size_t k = 0; k < part.size(); ++k) {
    box = k == 0 ? strokes[part[k]].box : (box | strokes[part[k]].box);
  }
  const float scale = std::max(1e-6f, std::max(box.width, box.height));
  const cv::Point2f origin = box.tl();
  auto toPart = [&](cv::Point2f p) { return (p - origin) / scale; };
  std::vector<Exemplar::Stroke> shape;
  for (int index : part) {
    const Exemplar::Stroke& stroke = strokes[index];
    shape.push_back({toPart(stroke.start), toPart(stroke.end), toPart(stroke.centroid),
                     cv::Rect2f(toPart(stroke.box.tl()), stroke.box.size() / scale),
                     stroke.ink_piece});
  }
  return shape;
}

ExemplarIndex::ExemplarIndex(std::vector<Exemplar> exemplars)
    : exemplars_(std::move(exemplars)), cells_(kGridCells * kGridCells) {
  for (size_t e = 0; e < exemplars_.size(); ++e) {
    if (exemplars_[e].fold < 0) {
      throw OrderError("stroke order: exemplar " + exemplars_[e].character + " has fold " +
                       std::to_string(exemplars_[e].fold));
    }
    folds_needed_ = std::max(folds_needed_, exemplars_[e].fold + 1);
    const auto& strokes = exemplars_[e].strokes;
    // Ascending indices are writing ranks: each piece's shape is in writing order.
    for (const auto& part : piecesOf(strokes)) {
      if (parts_by_count_.size() <= part.size()) parts_by_count_.resize(part.size() + 1);
      std::vector<Exemplar::Stroke> shape = inPartFrame(strokes, part);
      const cv::Point2f mean = meanCentroid(shape);
      parts_by_count_[part.size()].push_back({static_cast<int>(e), std::move(shape), mean});
    }
    for (size_t rank = 0; rank < strokes.size(); ++rank) {
      const cv::Point2f c = strokes[rank].centroid;
      cells_[cellOf(c.y) * kGridCells + cellOf(c.x)].push_back(
          {static_cast<int>(e), static_cast<int>(rank), c});
    }
  }
  for (auto& parts : parts_by_count_) {
    std::stable_sort(parts.begin(), parts.end(), [](const Part& a, const Part& b) {
      return a.mean_centroid.x < b.mean_centroid.x;
    });
  }
}

int ExemplarIndex::cellOf(float unit) {
  const int cell = static_cast<int>(std::floor(unit / kRecallMatchDistance));
  return std::clamp(cell, 0, kGridCells - 1);
}

const std::vector<ExemplarIndex::Part>& ExemplarIndex::partsOf(size_t count) const {
  static const std::vector<Part> kNone;
  return count < parts_by_count_.size() ? parts_by_count_[count] : kNone;
}

PairRecall recallPairs(const Exemplar& query, const ExemplarIndex& index, int folds,
                       const std::string& skip_character) {
  const size_t n = query.strokes.size();
  PairRecall recall;
  recall.weight_first.assign(folds, squareMatrix(n));
  if (index.foldsNeeded() > folds) {
    throw OrderError("stroke order: exemplars of " + std::to_string(index.foldsNeeded()) +
                     " folds in a " + std::to_string(folds) + "-fold model");
  }
  if (n < 2) return recall;
  // Each query stroke's nearest stroke in every exemplar near it, found through the grid.
  const size_t count = index.exemplars().size();
  constexpr float kLimit = static_cast<float>(kRecallMatchDistance);
  std::vector<float> nearest(n * count, kLimit * kLimit);
  std::vector<int> match(n * count, -1);
  std::vector<int> touched;  // exemplars with a match, in the order first met
  std::vector<char> seen(count, 0);
  for (size_t a = 0; a < n; ++a) {
    const Exemplar::Stroke& stroke = query.strokes[a];
    index.visitStrokesNear(stroke.centroid, [&](const ExemplarIndex::StrokeRef& ref) {
      // The grid's cells are wider than the limit: the centroids rule out most cheaply.
      const size_t slot = ref.exemplar * n + a;
      if (squared(stroke.centroid - ref.centroid) >= nearest[slot]) return;
      const float d = squaredDistance(stroke, index.exemplars()[ref.exemplar].strokes[ref.rank]);
      if (d >= nearest[slot]) return;
      nearest[slot] = d;
      match[slot] = ref.rank;
      if (!seen[ref.exemplar]) {
        seen[ref.exemplar] = 1;
        touched.push_back(ref.exemplar);
      }
    });
  }
  for (int e : touched) {
    const Exemplar& exemplar = index.exemplars()[e];
    if (!skip_character.empty() && exemplar.character == skip_character) continue;
    int matched = 0;
    for (size_t a = 0; a < n; ++a) matched += match[e * n + a] >= 0;
    if (matched < 2) continue;
    double weight = std::pow(static_cast<double>(matched), 3);
    if (static_cast<size_t>(matched) == n && exemplar.strokes.size() == n &&
        distinct(match.begin() + e * n, match.begin() + e * n + n)) {
      weight *= kCompleteMatchWeight;
    }
    auto& weight_first = recall.weight_first[exemplar.fold];
    for (size_t a = 0; a < n; ++a) {
      const int rank_a = match[e * n + a];
      if (rank_a < 0) continue;
      for (size_t b = 0; b < n; ++b) {
        const int rank_b = match[e * n + b];
        if (rank_b >= 0 && rank_a < rank_b) weight_first[a][b] += weight;
      }
    }
  }
  recallParts(query, index, skip_character, &recall);
  return recall;
}

std::vector<std::vector<double>> recallEvidence(const PairRecall& recall, int leave_out_fold) {
  const size_t n = recall.weight_first.empty() ? 0 : recall.weight_first.front().size();
  Matrix evidence = squareMatrix(n);
  // Full trust from a total weight of about e^8: one exemplar sharing 14 strokes, or several
  // sharing fewer.
  constexpr double kTrustedLogWeight = 8.0;
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      double first = 0, second = 0;
      for (int fold = 0; fold < static_cast<int>(recall.weight_first.size()); ++fold) {
        if (fold == leave_out_fold) continue;
        first += recall.weight_first[fold][a][b];
        second += recall.weight_first[fold][b][a];
      }
      const double total = first + second;
      if (total <= 0) continue;
      evidence[a][b] =
          (first - second) / total * std::min(1.0, std::log1p(total) / kTrustedLogWeight);
    }
  }
  return evidence;
}

}  // namespace shufa::order
