// Hungarian assignment, mask IoU, per-character scoring and aggregate statistics.
#include "eval/eval.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>

namespace shufa::eval {
namespace {

// Masks: a 10 x 10 frame with filled rectangles.
cv::Mat maskWith(std::initializer_list<cv::Rect> rects, cv::Size size = {10, 10},
                 unsigned char value = 255) {
  cv::Mat mask(size, CV_8U, cv::Scalar(0));
  for (const cv::Rect& rect : rects) mask(rect).setTo(value);
  return mask;
}

TEST(MaskIoUTest, BothEmptyIsZero) {
  EXPECT_EQ(maskIoU(maskWith({}), maskWith({})), 0.0);
  EXPECT_EQ(maskIoU(cv::Mat(), cv::Mat()), 0.0);
}

TEST(MaskIoUTest, IdenticalIsOne) {
  const cv::Mat a = maskWith({{1, 1, 3, 5}});
  EXPECT_DOUBLE_EQ(maskIoU(a, a.clone()), 1.0);
}

TEST(MaskIoUTest, DisjointIsZero) {
  EXPECT_EQ(maskIoU(maskWith({{0, 0, 3, 3}}), maskWith({{5, 5, 3, 3}})), 0.0);
  EXPECT_EQ(maskIoU(maskWith({{0, 0, 3, 3}}), maskWith({})), 0.0);
  EXPECT_EQ(maskIoU(maskWith({{0, 0, 3, 3}}), cv::Mat()), 0.0);
}

TEST(MaskIoUTest, PartialOverlap) {
  // 16 and 16 pixels sharing 8: 8 / 24.
  EXPECT_DOUBLE_EQ(maskIoU(maskWith({{0, 0, 4, 4}}), maskWith({{2, 0, 4, 4}})), 1.0 / 3.0);
  // A 2 x 2 square inside a 4 x 4 one: 4 / 16.
  EXPECT_DOUBLE_EQ(maskIoU(maskWith({{0, 0, 4, 4}}), maskWith({{1, 1, 2, 2}})), 0.25);
  // Two-part masks: {A, B} vs {A}: |A| / |A u B|.
  EXPECT_DOUBLE_EQ(maskIoU(maskWith({{0, 0, 2, 2}, {6, 6, 2, 2}}), maskWith({{0, 0, 2, 2}})), 0.5);
}

TEST(MaskIoUTest, AnyNonzeroValueIsSet) {
  // 1 & 254 == 0 bitwise, so the masks must be normalized before intersecting.
  const cv::Mat ones = maskWith({{0, 0, 4, 4}}, {10, 10}, 1);
  const cv::Mat other = maskWith({{0, 0, 4, 4}}, {10, 10}, 254);
  EXPECT_DOUBLE_EQ(maskIoU(ones, other), 1.0);
}

TEST(MaskIoUTest, RejectsMismatchedMasks) {
  EXPECT_THROW(maskIoU(maskWith({{0, 0, 2, 2}}), maskWith({{0, 0, 2, 2}}, {12, 10})),
               std::invalid_argument);
  EXPECT_THROW(maskIoU(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(0)), maskWith({})),
               std::invalid_argument);
}

// Bars on a 40 x 40 frame: stroke k is rows [4k + 1, 4k + 3) across columns [2, 38).
cv::Rect bar(int k) { return {2, 4 * k + 1, 36, 2}; }
cv::Mat barMask(int k) { return maskWith({bar(k)}, {40, 40}); }

TEST(ScoreCharacterTest, IdenticalMasksAreExact) {
  const std::vector<cv::Mat> truth = {barMask(0), barMask(1), barMask(2)};
  // Same strokes in another order: the paper gives no stroke order.
  const std::vector<cv::Mat> predicted = {barMask(2), barMask(0), barMask(1)};
  const CharacterScore score = scoreCharacter(predicted, truth);
  EXPECT_EQ(score.truth_strokes, 3);
  EXPECT_EQ(score.predicted_strokes, 3);
  EXPECT_EQ(score.matched, 3);
  EXPECT_DOUBLE_EQ(score.iou_sum, 3.0);
  EXPECT_TRUE(score.exact());
  EXPECT_TRUE(score.count_exact());
  EXPECT_EQ(score.truth_to_predicted, (std::vector<int>{1, 2, 0}));
  EXPECT_EQ(score.truth_iou, (std::vector<double>{1, 1, 1}));
}

TEST(ScoreCharacterTest, SplitStrokeIsNotExact) {
  // One 36-pixel-wide bar predicted as 21 + 15 pixel pieces: the larger piece matches
  // (IoU 21/36), the other is a false positive.
  const std::vector<cv::Mat> truth = {barMask(0), barMask(1)};
  const cv::Rect whole = bar(0);
  const cv::Rect left{whole.x, whole.y, 21, whole.height};
  const cv::Rect right{whole.x + 21, whole.y, whole.width - 21, whole.height};
  const std::vector<cv::Mat> predicted = {maskWith({left}, {40, 40}), maskWith({right}, {40, 40}),
                                          barMask(1)};
  const CharacterScore score = scoreCharacter(predicted, truth);
  EXPECT_EQ(score.matched, 2);
  EXPECT_FALSE(score.exact());
  EXPECT_FALSE(score.count_exact());
  EXPECT_EQ(score.truth_to_predicted, (std::vector<int>{0, 2}));
  EXPECT_NEAR(score.truth_iou[0], 21.0 / 36.0, 1e-12);
}

TEST(ScoreCharacterTest, ExtraStrokeLowersPrecision) {
  const std::vector<cv::Mat> truth = {barMask(0), barMask(1)};
  const std::vector<cv::Mat> predicted = {barMask(0), barMask(1), barMask(5)};
  const CharacterScore score = scoreCharacter(predicted, truth);
  EXPECT_EQ(score.matched, 2);
  EXPECT_FALSE(score.exact());
  Aggregate aggregate;
  aggregate.add(score, 1.0);
  EXPECT_DOUBLE_EQ(aggregate.precision(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(aggregate.recall(), 1.0);
  EXPECT_DOUBLE_EQ(aggregate.f1(), 0.8);
  EXPECT_DOUBLE_EQ(aggregate.meanIoU(), 1.0);
}

TEST(ScoreCharacterTest, MissingPredictionsLowerRecall) {
  const std::vector<cv::Mat> truth = {barMask(0), barMask(1)};
  const CharacterScore none = scoreCharacter({}, truth);
  EXPECT_EQ(none.matched, 0);
  EXPECT_EQ(none.predicted_strokes, 0);
  EXPECT_EQ(none.truth_to_predicted, (std::vector<int>{-1, -1}));
  EXPECT_FALSE(none.exact());

  const CharacterScore one = scoreCharacter({barMask(1)}, truth);
  EXPECT_EQ(one.matched, 1);
  EXPECT_EQ(one.truth_to_predicted, (std::vector<int>{-1, 0}));
  EXPECT_DOUBLE_EQ(one.iou_sum, 1.0);
}

TEST(ScoreCharacterTest, ThresholdAtHalfIsInclusive) {
  // Truth 10 x 10 = 100 px. Predicted 10 x 5 inside it: IoU exactly 0.5.
  const cv::Size frame{20, 20};
  const std::vector<cv::Mat> truth = {maskWith({{0, 0, 10, 10}}, frame)};
  const std::vector<cv::Mat> half = {maskWith({{0, 0, 10, 5}}, frame)};
  const CharacterScore at_half = scoreCharacter(half, truth);
  EXPECT_EQ(at_half.matched, 1);
  EXPECT_TRUE(at_half.exact());
  EXPECT_DOUBLE_EQ(at_half.iou_sum, 0.5);

  // 49 of 100 pixels: IoU 0.49, assigned by the Hungarian step but not a match.
  cv::Mat just_under = maskWith({{0, 0, 10, 4}}, frame);
  just_under(cv::Rect(0, 4, 9, 1)).setTo(255);
  const CharacterScore below = scoreCharacter({just_under}, truth);
  EXPECT_EQ(below.matched, 0);
  EXPECT_EQ(below.truth_to_predicted, std::vector<int>{-1});
  EXPECT_EQ(below.truth_iou, std::vector<double>{0.0});
  EXPECT_EQ(below.iou_sum, 0.0);
  EXPECT_FALSE(below.exact());
  EXPECT_TRUE(below.count_exact());

  // A stricter threshold rejects the 0.5 pair; a looser one accepts 0.49.
  EXPECT_EQ(scoreCharacter(half, truth, 0.6).matched, 0);
  EXPECT_EQ(scoreCharacter({just_under}, truth, 0.4).matched, 1);
}

TEST(ScoreCharacterTest, AssignmentBeatsGreedyOnOverlappingTruth) {
  // Ground-truth strokes overlap (kept in the corpus): truth 0 is rows 0-3, truth 1 rows
  // 0-7. IoU: A(rows 0-5) 2/3 and 3/4, B(rows 2-7) 1/4 and 3/4. Greedy may take the
  // tied best A-truth 1 (total 1.0); the assignment pairs A-truth 0, B-truth 1 (1.42).
  const cv::Size frame{20, 20};
  const cv::Mat truth0 = maskWith({{0, 0, 10, 4}}, frame);
  const cv::Mat truth1 = maskWith({{0, 0, 10, 8}}, frame);
  const cv::Mat a = maskWith({{0, 0, 10, 6}}, frame);
  const cv::Mat b = maskWith({{0, 2, 10, 6}}, frame);
  const CharacterScore score = scoreCharacter({a, b}, {truth0, truth1});
  EXPECT_EQ(score.truth_to_predicted, (std::vector<int>{0, 1}));
  EXPECT_EQ(score.matched, 2);
}

TEST(ScoreCharacterTest, RejectsMasksOfDifferentSizes) {
  EXPECT_THROW(scoreCharacter({maskWith({{0, 0, 2, 2}}, {20, 20})}, {barMask(0)}),
               std::invalid_argument);
}

TEST(AggregatePercentileTest, NearestRank) {
  std::vector<double> ten = {7, 3, 10, 1, 5, 9, 2, 8, 4, 6};
  EXPECT_EQ(nearestRankPercentile(ten, 50), 5);   // ceil(5) = 5th
  EXPECT_EQ(nearestRankPercentile(ten, 99), 10);  // ceil(9.9) = 10th
  EXPECT_EQ(nearestRankPercentile(ten, 90), 9);   // exactly the 9th
  EXPECT_EQ(nearestRankPercentile(ten, 1), 1);
  EXPECT_EQ(nearestRankPercentile(ten, 100), 10);

  std::vector<double> hundred(100);
  for (int i = 0; i < 100; ++i) hundred[i] = 100 - i;  // 100 .. 1
  EXPECT_EQ(nearestRankPercentile(hundred, 50), 50);
  EXPECT_EQ(nearestRankPercentile(hundred, 99), 99);

  std::vector<double> two_hundred(200);
  for (int i = 0; i < 200; ++i) two_hundred[i] = i + 1;
  EXPECT_EQ(nearestRankPercentile(two_hundred, 99), 198);

  EXPECT_EQ(nearestRankPercentile({4, 1, 3, 2}, 50), 2);  // even count: the lower middle
  EXPECT_EQ(nearestRankPercentile({42}, 99), 42);
  EXPECT_EQ(nearestRankPercentile({}, 50), 0);
  EXPECT_THROW(nearestRankPercentile({1}, 0), std::invalid_argument);
}

CharacterScore makeScore(int truth, int predicted, int matched, double iou_sum) {
  CharacterScore score;
  score.truth_strokes = truth;
  score.predicted_strokes = predicted;
  score.matched = matched;
  score.iou_sum = iou_sum;
  return score;
}

TEST(AggregateTest, EmptyIsAllZero) {
  const Aggregate aggregate;
  EXPECT_EQ(aggregate.precision(), 0);
  EXPECT_EQ(aggregate.recall(), 0);
  EXPECT_EQ(aggregate.f1(), 0);
  EXPECT_EQ(aggregate.meanIoU(), 0);
  EXPECT_EQ(aggregate.exactRate(), 0);
  EXPECT_EQ(aggregate.medianMs(), 0);
  EXPECT_EQ(aggregate.p99Ms(), 0);
  EXPECT_EQ(aggregate.charactersPerSecond(), 0);
  EXPECT_NO_THROW(aggregate.toJson().dump());
}

TEST(AggregateTest, TotalsRatesAndTimings) {
  Aggregate aggregate;
  aggregate.add(makeScore(3, 3, 3, 2.7), 3.0);  // exact
  aggregate.add(makeScore(2, 2, 1, 0.8), 1.0);  // count exact only
  aggregate.add(makeScore(5, 3, 2, 1.5), 2.0);  // neither
  aggregate.add(makeScore(4, 4, 4, 4.0), 6.0);  // exact
  EXPECT_EQ(aggregate.characters, 4);
  EXPECT_EQ(aggregate.truth_strokes, 14);
  EXPECT_EQ(aggregate.predicted_strokes, 12);
  EXPECT_EQ(aggregate.matched, 10);
  EXPECT_EQ(aggregate.exact, 2);
  EXPECT_EQ(aggregate.count_exact, 3);
  EXPECT_DOUBLE_EQ(aggregate.precision(), 10.0 / 12.0);
  EXPECT_DOUBLE_EQ(aggregate.recall(), 10.0 / 14.0);
  const double p = 10.0 / 12.0, r = 10.0 / 14.0;
  EXPECT_DOUBLE_EQ(aggregate.f1(), 2 * p * r / (p + r));
  EXPECT_DOUBLE_EQ(aggregate.meanIoU(), 9.0 / 14.0);
  EXPECT_DOUBLE_EQ(aggregate.exactRate(), 0.5);
  EXPECT_DOUBLE_EQ(aggregate.countExactRate(), 0.75);
  EXPECT_DOUBLE_EQ(aggregate.medianMs(), 2.0);  // {1, 2, 3, 6}: 2nd
  EXPECT_DOUBLE_EQ(aggregate.p99Ms(), 6.0);
  EXPECT_DOUBLE_EQ(aggregate.meanMs(), 3.0);
  EXPECT_DOUBLE_EQ(aggregate.charactersPerSecond(), 1000.0 / 3.0);

  const nlohmann::json json = aggregate.toJson();
  EXPECT_EQ(json.at("characters"), 4);
  EXPECT_EQ(json.at("truth_strokes"), 14);
  EXPECT_EQ(json.at("predicted_strokes"), 12);
  EXPECT_EQ(json.at("matched"), 10);
  EXPECT_EQ(json.at("exact"), 2);
  EXPECT_EQ(json.at("count_exact"), 3);
  EXPECT_DOUBLE_EQ(json.at("precision").get<double>(), aggregate.precision());
  EXPECT_DOUBLE_EQ(json.at("recall").get<double>(), aggregate.recall());
  EXPECT_DOUBLE_EQ(json.at("f1").get<double>(), aggregate.f1());
  EXPECT_DOUBLE_EQ(json.at("mean_iou").get<double>(), aggregate.meanIoU());
  EXPECT_DOUBLE_EQ(json.at("exact_rate").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(json.at("count_exact_rate").get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(json.at("median_ms").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(json.at("p99_ms").get<double>(), 6.0);
  EXPECT_DOUBLE_EQ(json.at("characters_per_second").get<double>(), 1000.0 / 3.0);
}

TEST(AggregateTest, P99OfManyTimings) {
  Aggregate aggregate;
  for (int i = 1; i <= 1000; ++i) aggregate.add(makeScore(1, 1, 1, 1), i);
  EXPECT_DOUBLE_EQ(aggregate.medianMs(), 500);
  EXPECT_DOUBLE_EQ(aggregate.p99Ms(), 990);
}

TEST(AggregateTest, MergeEqualsAddingEverything) {
  Aggregate first, second, all;
  first.add(makeScore(3, 3, 3, 3), 1);
  all.add(makeScore(3, 3, 3, 3), 1);
  second.add(makeScore(2, 1, 1, 0.5), 4);
  all.add(makeScore(2, 1, 1, 0.5), 4);
  first.merge(second);
  EXPECT_EQ(first.toJson(), all.toJson());
}

CharacterScore withMatches(std::vector<int> truth_to_predicted, int predicted) {
  CharacterScore score;
  score.truth_strokes = static_cast<int>(truth_to_predicted.size());
  score.predicted_strokes = predicted;
  for (int p : truth_to_predicted) score.matched += p >= 0;
  score.truth_to_predicted = std::move(truth_to_predicted);
  return score;
}

TEST(OrderScore, ExactNeedsEveryStrokeInOrder) {
  EXPECT_TRUE(withMatches({0, 1, 2}, 3).order_exact());
  EXPECT_FALSE(withMatches({0, 2, 1}, 3).order_exact());
  EXPECT_FALSE(withMatches({0, 1, -1}, 3).order_exact());  // a stroke unmatched
  EXPECT_FALSE(withMatches({0, 1, 2}, 4).order_exact());   // an extra stroke
}

TEST(OrderScore, KendallTauOverMatchedStrokes) {
  double tau = 0;
  ASSERT_TRUE(withMatches({0, 1, 2, 3}, 4).kendallTau(&tau));
  EXPECT_DOUBLE_EQ(tau, 1);
  ASSERT_TRUE(withMatches({3, 2, 1, 0}, 4).kendallTau(&tau));
  EXPECT_DOUBLE_EQ(tau, -1);
  // One swapped neighbour pair among 4: (5 - 1) / 6.
  ASSERT_TRUE(withMatches({1, 0, 2, 3}, 4).kendallTau(&tau));
  EXPECT_DOUBLE_EQ(tau, 4.0 / 6);
  // Unmatched strokes are left out: 0 and 2 keep their order.
  ASSERT_TRUE(withMatches({0, -1, 2}, 3).kendallTau(&tau));
  EXPECT_DOUBLE_EQ(tau, 1);
  EXPECT_FALSE(withMatches({0, -1}, 2).kendallTau(&tau));
}

TEST(OrderScore, AggregateAveragesTauOverCharactersWithPairs) {
  Aggregate aggregate;
  aggregate.add(withMatches({0, 1, 2}, 3), 1);  // exact, tau 1
  aggregate.add(withMatches({1, 0}, 2), 1);     // tau -1
  aggregate.add(withMatches({0, -1}, 2), 1);    // no pair: no tau
  EXPECT_EQ(aggregate.order_exact, 1);
  EXPECT_EQ(aggregate.tau_characters, 2);
  EXPECT_DOUBLE_EQ(aggregate.meanKendallTau(), 0);
  EXPECT_DOUBLE_EQ(aggregate.orderExactRate(), 1.0 / 3);
  EXPECT_EQ(aggregate.toJson().at("order_exact"), 1);
}

}  // namespace
}  // namespace shufa::eval
