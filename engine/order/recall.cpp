// Recall of characters whose order is known: the votes of exemplars that share strokes with
// the query in the same places (a radical, a component), which the order model adds to its
// trees' log-odds.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "order/order.hpp"

namespace shufa::order {
namespace {

/// A part's weight against a whole character's sharing as many strokes.
constexpr double kPartWeight = 16.0;

double distance(const Exemplar::Stroke& a, const Exemplar::Stroke& b) {
  return std::max(
      {cv::norm(a.start - b.start), cv::norm(a.end - b.end), cv::norm(a.centroid - b.centroid)});
}

using Matrix = std::vector<std::vector<double>>;

Matrix squareMatrix(size_t n) { return Matrix(n, std::vector<double>(n, 0)); }

/// For each query stroke, the nearest stroke of the exemplar within the match distance (its
/// writing rank), or -1.
std::vector<int> matchStrokes(const std::vector<Exemplar::Stroke>& query,
                              const std::vector<Exemplar::Stroke>& exemplar) {
  std::vector<int> match(query.size(), -1);
  for (size_t a = 0; a < query.size(); ++a) {
    double nearest = kRecallMatchDistance;
    for (size_t t = 0; t < exemplar.size(); ++t) {
      // The centroids alone rule out most candidates cheaply.
      const cv::Point2f gap = query[a].centroid - exemplar[t].centroid;
      if (std::abs(gap.x) >= nearest || std::abs(gap.y) >= nearest) continue;
      const double d = distance(query[a], exemplar[t]);
      if (d < nearest) {
        nearest = d;
        match[a] = static_cast<int>(t);
      }
    }
  }
  return match;
}

cv::Point2f meanCentroid(const std::vector<Exemplar::Stroke>& strokes) {
  cv::Point2f sum(0, 0);
  for (const auto& stroke : strokes) sum += stroke.centroid;
  return strokes.empty() ? sum : sum / static_cast<float>(strokes.size());
}

/// Whether every stroke found a stroke of its own.
bool oneToOne(const std::vector<int>& match) {
  std::vector<int> sorted = match;
  std::sort(sorted.begin(), sorted.end());
  return (sorted.empty() || sorted.front() >= 0) &&
         std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end();
}

/// The pieces recall compares: the XY cut's pieces and the whole, when of two or more
/// strokes. Stroke indices ascend within each piece (the cut keeps the order it is given).
std::vector<std::vector<int>> piecesOf(const std::vector<Exemplar::Stroke>& strokes) {
  std::vector<cv::Rect2d> boxes;
  for (const auto& stroke : strokes) boxes.push_back(stroke.box);
  std::vector<std::vector<int>> pieces = cutParts(boxes);
  if (strokes.size() >= 2) {
    std::vector<int> whole(strokes.size());
    std::iota(whole.begin(), whole.end(), 0);
    pieces.push_back(std::move(whole));
  }
  return pieces;
}

void recallParts(const Exemplar& query, const ExemplarIndex& index,
                 const std::string& skip_character, PairRecall* recall) {
  for (const auto& part : piecesOf(query.strokes)) {
    const std::vector<Exemplar::Stroke> shape = inPartFrame(query.strokes, part);
    const double weight = kPartWeight * std::pow(static_cast<double>(part.size()), 3);
    // Strokes matched one to one move the mean centroid by less than the match distance.
    const cv::Point2f mean = meanCentroid(shape);
    const auto& candidates = index.partsOf(part.size());
    const auto first = std::lower_bound(
        candidates.begin(), candidates.end(), mean.x - kRecallMatchDistance,
        [](const ExemplarIndex::Part& p, double x) { return p.mean_centroid.x < x; });
    for (auto it = first; it != candidates.end(); ++it) {
      const auto& candidate = *it;
      if (candidate.mean_centroid.x > mean.x + kRecallMatchDistance) break;
      if (std::abs(candidate.mean_centroid.y - mean.y) > kRecallMatchDistance) continue;
      const Exemplar& exemplar = index.exemplars()[candidate.exemplar];
      if (!skip_character.empty() && exemplar.character == skip_character) continue;
      const std::vector<int> match = matchStrokes(shape, candidate.shape);
      if (!oneToOne(match)) continue;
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
                     cv::Rect2f(toPart(stroke.box.tl()), stroke.box.size() / scale)});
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
          {static_cast<int>(e), static_cast<int>(rank)});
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
  std::vector<double> nearest(n * count, kRecallMatchDistance);
  std::vector<int> match(n * count, -1);
  std::vector<int> touched;  // exemplars with a match, in the order first met
  std::vector<char> seen(count, 0);
  for (size_t a = 0; a < n; ++a) {
    index.visitStrokesNear(query.strokes[a].centroid, [&](const ExemplarIndex::StrokeRef& ref) {
      const Exemplar& exemplar = index.exemplars()[ref.exemplar];
      const double d = distance(query.strokes[a], exemplar.strokes[ref.rank]);
      const size_t slot = a * count + ref.exemplar;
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
    for (size_t a = 0; a < n; ++a) matched += match[a * count + e] >= 0;
    if (matched < 2) continue;
    const double weight = std::pow(static_cast<double>(matched), 3);
    auto& weight_first = recall.weight_first[exemplar.fold];
    for (size_t a = 0; a < n; ++a) {
      const int rank_a = match[a * count + e];
      if (rank_a < 0) continue;
      for (size_t b = 0; b < n; ++b) {
        const int rank_b = match[b * count + e];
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
