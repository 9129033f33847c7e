// Scoring decomposed strokes against ground truth: Hungarian assignment on mask IoU.
#include "eval/eval.hpp"
#include "math/mask_box.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace shufa::eval {

namespace {

/// A mask reduced to what IoU needs: 0/255 pixels, their count and bounding box.
struct PreparedMask {
  cv::Mat binary;  // CV_8U 0/255, or empty when the mask is empty
  int area = 0;
  cv::Rect box;
};

PreparedMask prepareMask(const cv::Mat& mask, const char* what) {
  PreparedMask prepared;
  if (mask.empty()) return prepared;
  if (mask.type() != CV_8UC1) {
    throw std::invalid_argument(std::string("mask IoU: ") + what + " mask is not CV_8UC1");
  }
  // Normalize so bitwise AND is a set intersection even for 0/1 vs 0/255 style masks.
  cv::compare(mask, 0, prepared.binary, cv::CMP_NE);
  prepared.area = cv::countNonZero(prepared.binary);
  if (prepared.area > 0) prepared.box = math::maskBox(prepared.binary);
  return prepared;
}

void checkSameSize(const cv::Mat& a, const cv::Mat& b) {
  if (!a.empty() && !b.empty() && a.size() != b.size()) {
    throw std::invalid_argument("mask IoU: masks of different sizes (" + std::to_string(a.cols) +
                                "x" + std::to_string(a.rows) + " vs " + std::to_string(b.cols) +
                                "x" + std::to_string(b.rows) + ")");
  }
}

double preparedIoU(const PreparedMask& a, const PreparedMask& b) {
  if (a.area + b.area == 0) return 0;
  int intersection = 0;
  // Only the overlap of the bounding boxes can hold common pixels; strokes are small
  // relative to the frame, so this skips most of the work (and all of it when disjoint).
  const cv::Rect overlap = a.box & b.box;
  if (a.area > 0 && b.area > 0 && overlap.area() > 0) {
    cv::Mat common;
    cv::bitwise_and(a.binary(overlap), b.binary(overlap), common);
    intersection = cv::countNonZero(common);
  }
  const int union_area = a.area + b.area - intersection;
  return static_cast<double>(intersection) / union_area;
}

}  // namespace

double maskIoU(const cv::Mat& a, const cv::Mat& b) {
  checkSameSize(a, b);
  return preparedIoU(prepareMask(a, "first"), prepareMask(b, "second"));
}

CharacterScore scoreCharacter(const std::vector<cv::Mat>& predicted,
                              const std::vector<cv::Mat>& truth, double min_iou) {
  CharacterScore result;
  result.truth_strokes = static_cast<int>(truth.size());
  result.predicted_strokes = static_cast<int>(predicted.size());
  result.truth_to_predicted.assign(truth.size(), -1);
  result.truth_iou.assign(truth.size(), 0.0);
  if (predicted.empty() || truth.empty()) return result;

  std::vector<PreparedMask> prepared_predicted, prepared_truth;
  prepared_predicted.reserve(predicted.size());
  prepared_truth.reserve(truth.size());
  for (const cv::Mat& mask : predicted)
    prepared_predicted.push_back(prepareMask(mask, "predicted"));
  for (const cv::Mat& mask : truth) prepared_truth.push_back(prepareMask(mask, "truth"));
  for (const cv::Mat& p : predicted) {
    for (const cv::Mat& t : truth) checkSameSize(p, t);
  }

  std::vector<std::vector<double>> iou(predicted.size(), std::vector<double>(truth.size(), 0.0));
  for (size_t p = 0; p < predicted.size(); ++p) {
    for (size_t t = 0; t < truth.size(); ++t) {
      iou[p][t] = preparedIoU(prepared_predicted[p], prepared_truth[t]);
    }
  }

  const std::vector<int> assignment = maximizeAssignment(iou);
  for (size_t p = 0; p < assignment.size(); ++p) {
    const int t = assignment[p];
    if (t < 0) continue;
    const double value = iou[p][t];
    // The assignment maximizes total IoU; a weak pair is still no match (counts 0).
    if (value < min_iou) continue;
    ++result.matched;
    result.iou_sum += value;
    result.truth_to_predicted[t] = static_cast<int>(p);
    result.truth_iou[t] = value;
  }
  return result;
}

bool CharacterScore::order_exact() const {
  if (!exact()) return false;
  for (size_t t = 1; t < truth_to_predicted.size(); ++t) {
    if (truth_to_predicted[t] < truth_to_predicted[t - 1]) return false;
  }
  return true;
}

bool CharacterScore::kendallTau(double* tau) const {
  std::vector<int> positions;
  for (int p : truth_to_predicted) {
    if (p >= 0) positions.push_back(p);
  }
  if (positions.size() < 2) return false;
  const auto [concordant, discordant] = concordantPairs(positions);
  *tau = static_cast<double>(concordant - discordant) / (concordant + discordant);
  return true;
}

std::pair<long, long> concordantPairs(const std::vector<int>& positions) {
  long concordant = 0, discordant = 0;
  for (size_t i = 0; i < positions.size(); ++i) {
    for (size_t j = i + 1; j < positions.size(); ++j) {
      ++(positions[i] < positions[j] ? concordant : discordant);
    }
  }
  return {concordant, discordant};
}

double nearestRankPercentile(std::vector<double> values, int percent) {
  if (values.empty()) return 0;
  if (percent < 1 || percent > 100) {
    throw std::invalid_argument("nearestRankPercentile: percent must be in 1..100");
  }
  // Integer ceil(percent * n / 100): a floating product like 0.99 * 100 may land just
  // above an integer and shift the rank by one.
  const long n = static_cast<long>(values.size());
  const long rank = (percent * n + 99) / 100;
  const auto nth = values.begin() + (rank - 1);
  std::nth_element(values.begin(), nth, values.end());
  return *nth;
}

void Aggregate::add(const CharacterScore& score, double ms) {
  ++characters;
  truth_strokes += score.truth_strokes;
  predicted_strokes += score.predicted_strokes;
  matched += score.matched;
  iou_sum += score.iou_sum;
  if (score.exact()) ++exact;
  if (score.count_exact()) ++count_exact;
  if (score.order_exact()) ++order_exact;
  if (double tau = 0; score.kendallTau(&tau)) {
    tau_sum += tau;
    ++tau_characters;
  }
  milliseconds.push_back(ms);
}

void Aggregate::merge(const Aggregate& other) {
  characters += other.characters;
  truth_strokes += other.truth_strokes;
  predicted_strokes += other.predicted_strokes;
  matched += other.matched;
  iou_sum += other.iou_sum;
  exact += other.exact;
  count_exact += other.count_exact;
  order_exact += other.order_exact;
  tau_sum += other.tau_sum;
  tau_characters += other.tau_characters;
  milliseconds.insert(milliseconds.end(), other.milliseconds.begin(), other.milliseconds.end());
}

namespace {
double ratio(double numerator, double denominator) {
  return denominator > 0 ? numerator / denominator : 0.0;
}
}  // namespace

double Aggregate::precision() const { return ratio(matched, predicted_strokes); }
double Aggregate::recall() const { return ratio(matched, truth_strokes); }
double Aggregate::f1() const {
  const double p = precision(), r = recall();
  return ratio(2 * p * r, p + r);
}
double Aggregate::meanIoU() const { return ratio(iou_sum, truth_strokes); }
double Aggregate::exactRate() const { return ratio(exact, characters); }
double Aggregate::countExactRate() const { return ratio(count_exact, characters); }
double Aggregate::orderExactRate() const { return ratio(order_exact, characters); }
double Aggregate::meanKendallTau() const { return ratio(tau_sum, tau_characters); }
double Aggregate::medianMs() const { return nearestRankPercentile(milliseconds, 50); }
double Aggregate::p99Ms() const { return nearestRankPercentile(milliseconds, 99); }
double Aggregate::meanMs() const {
  if (milliseconds.empty()) return 0;
  return std::accumulate(milliseconds.begin(), milliseconds.end(), 0.0) /
         static_cast<double>(milliseconds.size());
}
double Aggregate::charactersPerSecond() const {
  // 0 rather than infinity when nothing was timed: JSON has no infinity.
  const double mean = meanMs();
  return mean > 0 ? 1000.0 / mean : 0.0;
}

nlohmann::json Aggregate::toJson() const {
  return {
      {"characters", characters},
      {"truth_strokes", truth_strokes},
      {"predicted_strokes", predicted_strokes},
      {"matched", matched},
      {"iou_sum", iou_sum},
      {"exact", exact},
      {"count_exact", count_exact},
      {"precision", precision()},
      {"recall", recall()},
      {"f1", f1()},
      {"mean_iou", meanIoU()},
      {"exact_rate", exactRate()},
      {"count_exact_rate", countExactRate()},
      {"order_exact", order_exact},
      {"order_exact_rate", orderExactRate()},
      {"kendall_tau_characters", tau_characters},
      {"mean_kendall_tau", meanKendallTau()},
      {"timed_calls", static_cast<long>(milliseconds.size())},
      {"mean_ms", meanMs()},
      {"median_ms", medianMs()},
      {"p99_ms", p99Ms()},
      {"characters_per_second", charactersPerSecond()},
  };
}

}  // namespace shufa::eval
