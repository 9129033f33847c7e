// Writing direction: skeletons run from where the brush starts.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

std::vector<double> taper(size_t n, double first, double last) {
  std::vector<double> widths;
  for (size_t i = 0; i < n; ++i) widths.push_back(first + (last - first) * i / (n - 1.0));
  return widths;
}

std::vector<cv::Point2d> line(cv::Point2d from, cv::Point2d to, int n = 20) {
  std::vector<cv::Point2d> points;
  for (int i = 0; i < n; ++i) points.push_back(from + (to - from) * (i / (n - 1.0)));
  return points;
}

TEST(RunsBackwards, ScanOrderStandsForLevelAndFallingStrokes) {
  const DecomposeParams params;
  // 横 left to right, 竖 top to bottom, 捺 down to the right: never turned round, even
  // when the far end is the thicker one.
  EXPECT_FALSE(runsBackwards(line({10, 80}, {150, 78}), taper(20, 8, 20), params));
  EXPECT_FALSE(runsBackwards(line({80, 10}, {80, 150}), taper(20, 8, 20), params));
  EXPECT_FALSE(runsBackwards(line({20, 20}, {140, 140}), taper(20, 8, 20), params));
}

TEST(RunsBackwards, RisingStrokesStartAtTheThickEnd) {
  const DecomposeParams params;
  // A column scan of a rising stroke begins at its lower left: a 提 (thick there) keeps
  // it, a flat 撇 (thick at the upper right) is turned round.
  EXPECT_FALSE(runsBackwards(line({20, 120}, {140, 60}), taper(20, 16, 4), params));
  EXPECT_TRUE(runsBackwards(line({20, 120}, {140, 60}), taper(20, 4, 16), params));
  // A row scan of a steep rising stroke begins at its top: a 撇 keeps it.
  EXPECT_FALSE(runsBackwards(line({120, 20}, {60, 140}), taper(20, 16, 4), params));
  EXPECT_TRUE(runsBackwards(line({120, 20}, {60, 140}), taper(20, 4, 16), params));
  // Ends of similar width: the scan order stands.
  EXPECT_FALSE(runsBackwards(line({20, 120}, {140, 60}), taper(20, 10, 12), params));
}

// On the corpus: each decomposed stroke starts nearer its ground-truth median's start.
TEST(StrokeDirection, DecomposedStrokesStartWhereTheCorpusStarts) {
  const corpus::Corpus corpus(corpus::defaultSources());
  for (const char* character : {"千", "人", "大", "火", "小", "永"}) {
    SCOPED_TRACE(character);
    const corpus::GroundTruth truth = corpus.render(character, 160);
    const DecompositionResult result = decompose(truth.outline_image);
    for (const Stroke& stroke : result.strokes) {
      // The ground-truth stroke this one overlaps most.
      size_t best = 0;
      int best_overlap = -1;
      for (size_t t = 0; t < truth.stroke_masks.size(); ++t) {
        cv::Mat common;
        cv::bitwise_and(stroke.mask_input, truth.stroke_masks[t], common);
        if (cv::countNonZero(common) > best_overlap) {
          best_overlap = cv::countNonZero(common);
          best = t;
        }
      }
      const auto& median = truth.medians[best];
      const cv::Point2d start = stroke.skeleton_input.front(), end = stroke.skeleton_input.back();
      EXPECT_LT(cv::norm(start - median.front()) + cv::norm(end - median.back()),
                cv::norm(start - median.back()) + cv::norm(end - median.front()))
          << "stroke " << truth.type_names.at(best);
      EXPECT_EQ(stroke.points_input.front(), start);
    }
  }
}

}  // namespace
}  // namespace shufa::decompose
