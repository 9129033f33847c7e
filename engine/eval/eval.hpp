// Scoring decomposed strokes against ground truth: Hungarian assignment on mask IoU.
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <string>
#include <utility>
#include <vector>

#include "math/assignment.hpp"

namespace shufa::eval {

/// Hungarian assignment (see math/assignment.hpp); kept here for the scoring API.
using math::maximizeAssignment;

/// IoU of two CV_8U masks of the same size (nonzero = set); 0 when both are empty.
double maskIoU(const cv::Mat& a, const cv::Mat& b);

/// How the predicted strokes of one character match its ground truth.
struct CharacterScore {
  int truth_strokes = 0;
  int predicted_strokes = 0;
  int matched = 0;                      ///< Assigned pairs with IoU >= min_iou.
  double iou_sum = 0;                   ///< Over ground-truth strokes, unmatched count 0.
  std::vector<int> truth_to_predicted;  ///< -1 where unmatched.
  std::vector<double> truth_iou;        ///< IoU of each ground-truth stroke's match (0 if none).
  bool exact() const { return matched == truth_strokes && predicted_strokes == truth_strokes; }
  bool count_exact() const { return predicted_strokes == truth_strokes; }
  /// Predicted strokes are listed in predicted writing order: exact, and the matches of the
  /// ground-truth strokes (listed in writing order) come in the same order.
  bool order_exact() const;
  /// Kendall tau between ground-truth and predicted order over matched strokes, in [-1, 1];
  /// false when fewer than two strokes matched.
  bool kendallTau(double* tau) const;
};

/// Pairs of a ranking that keep their order (first) and that swap it (second): over all
/// i < j, whether positions[i] < positions[j].
std::pair<long, long> concordantPairs(const std::vector<int>& positions);

/// Hungarian assignment on IoU; a match needs IoU >= min_iou.
CharacterScore scoreCharacter(const std::vector<cv::Mat>& predicted,
                              const std::vector<cv::Mat>& truth, double min_iou = 0.5);

/// Running totals over many characters.
struct Aggregate {
  long characters = 0;
  long truth_strokes = 0;
  long predicted_strokes = 0;
  long matched = 0;
  double iou_sum = 0;
  long exact = 0;
  long count_exact = 0;
  long order_exact = 0;
  double tau_sum = 0;
  long tau_characters = 0;           ///< Characters with at least two matched strokes.
  std::vector<double> milliseconds;  ///< Per character, for median and p99.

  void add(const CharacterScore& score, double ms);
  double precision() const;
  double recall() const;
  double f1() const;
  double meanIoU() const;
  double exactRate() const;
  double countExactRate() const;
  double orderExactRate() const;
  double meanKendallTau() const;  ///< Over tau_characters.
  double medianMs() const;
  double p99Ms() const;
  double charactersPerSecond() const;  ///< 1000 / mean ms.
  nlohmann::json toJson() const;

  double meanMs() const;  ///< 0 when nothing was timed.
  /// Adds another aggregate's totals and timings (for per-thread or per-group partials).
  void merge(const Aggregate& other);
};

/// Nearest-rank percentile (percent in 1..100): the ceil(percent/100 * n)-th smallest value;
/// 0 for an empty list.
double nearestRankPercentile(std::vector<double> values, int percent);

}  // namespace shufa::eval
