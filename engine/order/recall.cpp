// Recall of characters whose order is known: the votes of exemplars that share strokes with
// the query in the same places (a radical, a component), for the order model's features.
#include <algorithm>
#include <cmath>

#include "order/order.hpp"

namespace shufa::order {
namespace {

double distance(const Exemplar::Stroke& a, const Exemplar::Stroke& b) {
  return std::max(
      {cv::norm(a.start - b.start), cv::norm(a.end - b.end), cv::norm(a.centroid - b.centroid)});
}

using Matrix = std::vector<std::vector<double>>;

Matrix squareMatrix(size_t n) { return Matrix(n, std::vector<double>(n, 0)); }

/// For each query stroke, the nearest stroke of the exemplar within the match distance (its
/// writing rank), or -1.
std::vector<int> matchStrokes(const Exemplar& query, const Exemplar& exemplar) {
  std::vector<int> match(query.strokes.size(), -1);
  for (size_t a = 0; a < query.strokes.size(); ++a) {
    double nearest = kRecallMatchDistance;
    for (size_t t = 0; t < exemplar.strokes.size(); ++t) {
      // The centroids alone rule out most candidates cheaply.
      const cv::Point2f gap = query.strokes[a].centroid - exemplar.strokes[t].centroid;
      if (std::abs(gap.x) >= nearest || std::abs(gap.y) >= nearest) continue;
      const double d = distance(query.strokes[a], exemplar.strokes[t]);
      if (d < nearest) {
        nearest = d;
        match[a] = static_cast<int>(t);
      }
    }
  }
  return match;
}

}  // namespace

PairRecall recallPairs(const Exemplar& query, const std::vector<Exemplar>& exemplars, int folds,
                       const std::string& skip_character) {
  const size_t n = query.strokes.size();
  PairRecall recall;
  recall.weight_first.assign(folds, squareMatrix(n));
  if (n < 2) return recall;
  for (const Exemplar& exemplar : exemplars) {
    if (exemplar.fold < 0 || exemplar.fold >= folds) {
      throw OrderError("stroke order: exemplar of fold " + std::to_string(exemplar.fold) +
                       " in a " + std::to_string(folds) + "-fold model");
    }
    if (!skip_character.empty() && exemplar.character == skip_character) continue;
    const std::vector<int> match = matchStrokes(query, exemplar);
    const auto matched = std::count_if(match.begin(), match.end(), [](int m) { return m >= 0; });
    if (matched < 2) continue;
    const double weight = std::pow(static_cast<double>(matched), 3);
    auto& weight_first = recall.weight_first[exemplar.fold];
    for (size_t a = 0; a < n; ++a) {
      for (size_t b = 0; b < n; ++b) {
        if (match[a] >= 0 && match[b] >= 0 && match[a] < match[b]) weight_first[a][b] += weight;
      }
    }
  }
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
