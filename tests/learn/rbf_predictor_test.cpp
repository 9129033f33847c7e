// The fast prediction against libsvm's own, on every stroke of the corpus data set the build
// trained the shipped classifier from: the same type, probabilities within 1e-9.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "learn/classify.hpp"
#include "learn/dataset.hpp"

namespace shufa::learn {
namespace {

TEST(FastPrediction, MatchesLibsvmOnEveryCorpusStroke) {
  const auto classifier = StrokeClassifier::load(defaultClassifierPath());
  std::ifstream in(defaultCorpusDatasetPath());
  ASSERT_TRUE(in) << defaultCorpusDatasetPath();
  const auto strokes = datasetFromJson(nlohmann::json::parse(in), "corpus");
  ASSERT_GT(strokes.size(), 20000u);
  double worst = 0;
  size_t compared = 0;
  // In batches of 1 to 13 strokes, as characters come, so that both paths are checked.
  std::vector<Prediction> batch;
  for (size_t i = 0; i < strokes.size(); ++i) {
    const auto& stroke = strokes[i];
    if (batch.empty()) {
      std::vector<std::vector<double>> features;
      for (size_t j = i; j < std::min(strokes.size(), i + 1 + i % 13); ++j)
        features.push_back(strokes[j].features);
      batch = classifier.predictAll(features);
      std::reverse(batch.begin(), batch.end());
    }
    const Prediction fast = batch.back();
    batch.pop_back();
    const Prediction reference = classifier.predictByLibsvm(stroke.features);
    ASSERT_EQ(fast.type, reference.type) << compared;
    ASSERT_EQ(fast.probabilities.size(), reference.probabilities.size());
    for (const auto& entry : reference.probabilities) {
      const std::string& type = entry.first;
      const auto found = std::find_if(fast.probabilities.begin(), fast.probabilities.end(),
                                      [&](const auto& other) { return other.first == type; });
      ASSERT_NE(found, fast.probabilities.end()) << type;
      worst = std::max(worst, std::abs(found->second - entry.second));
    }
    ++compared;
  }
  EXPECT_LE(worst, 1e-9) << "largest probability difference over " << compared << " strokes";
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", worst);
  RecordProperty("largest_difference", text);
}

}  // namespace
}  // namespace shufa::learn
