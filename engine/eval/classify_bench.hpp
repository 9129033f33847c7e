// Stroke classification benchmark: the classifier trained on characters of four folds
// (core::foldOf, 5 folds) and measured on the characters of the fifth, on ground-truth
// medians and end to end on decomposed strokes, for the five classes and the full taxonomy,
// with the paper's own small protocol beside it.
#pragma once

#include <nlohmann/json.hpp>

#include "eval/classify_data.hpp"
#include "learn/classify.hpp"

namespace shufa::eval {

struct ClassifyBenchOptions {
  learn::SvmParams svm{32, 16};  ///< As `shufa train classifier` uses by default.
  int test_fold = 0;             ///< Of 5.
  int paper_train_per_class = 20;
  int paper_test_per_class = 10;
  unsigned seed = 1;             ///< For the paper protocol's draw of strokes.
  bool train_medians = false;    ///< Train on ground-truth medians too ...
  bool train_decomposed = true;  ///< ... and/or decomposed strokes (as shipped: these alone).
};

/// Report: {strokes{medians, decomposed, unmatched}, five{medians{...}, end_to_end{...}},
/// full{medians{...}, end_to_end{...}}, paper_protocol{ours{test{...}}, paper_parameters{...}}}
/// where each {...} is {accuracy, strokes, per_class_recall{}, confusion{classes, counts}},
/// plus training_seconds, support_vectors and predict_us_per_stroke per model.
nlohmann::json runClassifyBench(const ClassifyData& data, const ClassifyBenchOptions& options);

/// A confusion matrix as JSON: {accuracy, strokes, per_class_recall, confusion}.
nlohmann::json confusionJson(const learn::ConfusionMatrix& matrix);

}  // namespace shufa::eval
