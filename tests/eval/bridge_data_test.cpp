// Labels for the learned bridge check, and how often the shipped check agrees with them on
// characters it never saw (each judged by its held-out fold).
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "corpus/corpus.hpp"
#include "eval/bridge_data.hpp"

namespace shufa::eval {
namespace {

cv::Mat rectMask(cv::Rect r) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8U);
  cv::rectangle(mask, r, cv::Scalar(255), cv::FILLED);
  return mask;
}

TEST(BridgeData, SegmentsAlongStrokeEdgesSeparateThem) {
  // A bar across the top of a post (丁): the bridge is the bar's lower edge over the post.
  const std::vector<cv::Mat> masks = {rectMask({10, 20, 80, 12}), rectMask({44, 20, 12, 70})};
  EXPECT_EQ(separatesStrokes(masks, {44, 32}, {56, 32}), 1);  // under the bar, over the post
  EXPECT_EQ(separatesStrokes(masks, {20, 21}, {20, 31}), 0);  // across the bar alone
  EXPECT_EQ(separatesStrokes(masks, {5, 80}, {30, 80}), -1);  // on paper
  // Where the post crosses the bar both strokes cover it: the crossing's edges separate,
  // a cut inside it does not.
  EXPECT_EQ(separatesStrokes(masks, {44, 21}, {44, 31}), 1);
  EXPECT_EQ(separatesStrokes(masks, {47, 24}, {53, 28}), 0);
  // Across the post below the bar: one stroke on both sides.
  EXPECT_EQ(separatesStrokes(masks, {44, 60}, {56, 60}), 0);
}

TEST(BridgeData, HeldOutCheckAgreesWithTheGroundTruth) {
  const corpus::Corpus corpus(corpus::defaultSources());
  const auto examples = bridgeExamples(corpus, 300, 5, 2);
  ASSERT_GT(examples.size(), 3000u);
  const decompose::DecomposeParams params;
  long agree = 0, separating = 0;
  for (const auto& example : examples) {
    separating += example.label == 1;
    const bool pass = decompose::shippedBridgeTrees().predict(
                          example.features.data(), example.fold) >= params.bridges.bridge_min_probability;
    agree += pass == (example.label == 1);
  }
  // Measured 90.4% on these 6,852 candidates at the shipped 0.8 (87.2% at 0.25); the
  // formula alone (all pass) is right on the 80.2% that separate strokes.
  EXPECT_GT(agree, 0.89 * examples.size());
  EXPECT_GT(agree, separating + 0.08 * examples.size());
}

}  // namespace
}  // namespace shufa::eval
