// Accuracy floors of the stroke classifier on a fixed split of the corpus by character
// (train: folds 1-4 of the top 600, test: fold 0), measured 2026-12-14 (docs/benchmarks.md).
#include <gtest/gtest.h>

#include "eval/classify_bench.hpp"
#include "eval/classify_data.hpp"
#include "order/order.hpp"

namespace shufa::eval {
namespace {

const ClassifyData& top600() {
  static const ClassifyData data = [] {
    const corpus::Corpus corpus(corpus::defaultSources());
    return classifyData(corpus, corpus.topCharacters(600), {}, "outline", 2);
  }();
  return data;
}

struct Split {
  std::vector<learn::LabeledStroke> train, test_medians, test_decomposed;
};

Split split(learn::LabelSet set) {
  Split s;
  for (const auto& stroke : learn::withLabels(top600().medians, set)) {
    (core::foldOf(stroke.character, 5) == 0 ? s.test_medians : s.train).push_back(stroke);
  }
  for (const auto& stroke : learn::withLabels(top600().decomposed, set)) {
    (core::foldOf(stroke.character, 5) == 0 ? s.test_decomposed : s.train).push_back(stroke);
  }
  return s;
}

TEST(ClassifyFloor, LabeledDataFromTheCorpus) {
  const ClassifyData& data = top600();
  EXPECT_EQ(data.characters, 600);
  // Every ground-truth stroke gives a median; nearly every one is found by decomposition.
  EXPECT_GT(data.decomposed.size(), 0.9 * data.medians.size());
  EXPECT_LT(data.unmatched_strokes, 0.1 * data.decomposed.size());
}

TEST(ClassifyFloor, FiveClassesHeldOut) {
  const Split s = split(learn::LabelSet::kPaper);
  learn::SvmParams svm{32, 16};
  svm.probability = false;
  const auto model = learn::StrokeClassifier::train(s.train, svm, learn::LabelSet::kPaper);
  EXPECT_GE(learn::evaluate(model, s.test_medians).accuracy(),
            0.98);  // measured 0.994 (641 strokes)
  EXPECT_GE(learn::evaluate(model, s.test_decomposed).accuracy(), 0.975);  // measured 0.990 (617)
}

TEST(ClassifyFloor, FullTaxonomyHeldOut) {
  const Split s = split(learn::LabelSet::kFull);
  learn::SvmParams svm{32, 16};
  svm.probability = false;
  const auto model = learn::StrokeClassifier::train(s.train, svm);
  EXPECT_GE(learn::evaluate(model, s.test_decomposed).accuracy(), 0.93);  // measured 0.947 (806)
}

}  // namespace
}  // namespace shufa::eval
