// Degraded benchmark pages: reproducible, and the ground truth follows the ink.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "corpus/corpus.hpp"
#include "eval/degrade.hpp"
#include "eval/eval.hpp"

namespace shufa::eval {
namespace {

const corpus::GroundTruth& truthOf永() {
  static const corpus::GroundTruth truth =
      corpus::Corpus(corpus::defaultSources()).render("永", 300);
  return truth;
}

cv::Mat darkPixels(const cv::Mat& bgr, int below) {
  cv::Mat grey, dark;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::threshold(grey, dark, below, 255, cv::THRESH_BINARY_INV);
  return dark;
}

cv::Mat unionOf(const std::vector<cv::Mat>& masks) {
  cv::Mat all = cv::Mat::zeros(masks.front().size(), CV_8U);
  for (const auto& mask : masks) all |= mask;
  return all;
}

TEST(DegradePage, SameSeedSamePage) {
  const auto a = degradePage(truthOf永(), degradationNames(), 9);
  const auto b = degradePage(truthOf永(), degradationNames(), 9);
  const auto c = degradePage(truthOf永(), degradationNames(), 10);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_L1), 0);
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_L1), 0);
  EXPECT_EQ(a.image.size(), cv::Size(480, 480));
  EXPECT_EQ(a.image.type(), CV_8UC3);
}

TEST(DegradePage, MasksFollowTheInkThroughRotation) {
  for (const auto& set : {"page", "rotate"}) {
    SCOPED_TRACE(set);
    const auto page = degradePage(truthOf永(), degradationsOf(set), 5);
    ASSERT_EQ(page.stroke_masks.size(), truthOf永().stroke_masks.size());
    EXPECT_GT(maskIoU(darkPixels(page.image, 128), unionOf(page.stroke_masks)), 0.95);
  }
}

TEST(DegradePage, RotationShowsThePageBeyondTheFrameNotAMirror) {
  // Ink along the glyph's top and left edges, on a page with almost no margin: turning the
  // page moves some of it out of the frame, and none may come back mirrored.
  corpus::GroundTruth truth;
  cv::Mat mask = cv::Mat::zeros(300, 300, CV_8U);
  cv::rectangle(mask, cv::Rect(0, 0, 300, 30), cv::Scalar(255), cv::FILLED);
  cv::rectangle(mask, cv::Rect(0, 0, 30, 300), cv::Scalar(255), cv::FILLED);
  truth.outline_image = cv::Mat(300, 300, CV_8U, cv::Scalar(255));
  truth.outline_image.setTo(0, mask);
  truth.stroke_masks = {mask};
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    const auto page = degradePage(truth, {"rotate"}, seed, 310);
    ASSERT_EQ(page.image.size(), cv::Size(310, 310));
    cv::Mat near_truth;
    cv::dilate(page.stroke_masks[0], near_truth, cv::Mat(), cv::Point(-1, -1), 2);
    EXPECT_EQ(cv::countNonZero(darkPixels(page.image, 128) & ~near_truth), 0);
  }
}

TEST(DegradePage, EachDegradationChangesThePage) {
  const auto clean = degradePage(truthOf永(), {}, 5);
  for (const auto& name : degradationNames()) {
    SCOPED_TRACE(name);
    const auto page = degradePage(truthOf永(), {name}, 5);
    EXPECT_GT(cv::norm(clean.image, page.image, cv::NORM_L1), 1000.0);
  }
}

TEST(DegradePage, UnknownNamesAndOversizedGlyphsAreRefused) {
  EXPECT_THROW(degradePage(truthOf永(), {"smudge"}, 1), std::invalid_argument);
  EXPECT_THROW(degradationsOf("smudge"), std::invalid_argument);
  EXPECT_THROW(degradePage(truthOf永(), {}, 1, 300), std::invalid_argument);
  EXPECT_EQ(degradationsOf("combined"), degradationNames());
  EXPECT_TRUE(degradationsOf("page").empty());
}

}  // namespace
}  // namespace shufa::eval
