// Labeled stroke data sets: their JSON and libsvm text forms (for export, import and the
// build's corpus set), and cross-validation split by character with a confusion matrix.
#pragma once

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "learn/classify.hpp"

namespace shufa::learn {

/// The sorted distinct types of a set of strokes: the classes of its JSON and libsvm forms.
std::vector<std::string> datasetClasses(const std::vector<LabeledStroke>& strokes);

/// {"format": "shufa-strokes/1", "name", "classes": [...], "strokes": [{"type", "character",
/// "source", "features": [...]}]}.
nlohmann::json datasetToJson(const std::vector<LabeledStroke>& strokes, const std::string& name);

/// The strokes of a JSON data set. Every stroke needs a non-empty type and `features` finite
/// numbers of the length `FeatureParams` gives (28); throws ClassifyError naming `origin` and
/// the stroke otherwise.
std::vector<LabeledStroke> datasetFromJson(const nlohmann::json& json, const std::string& origin,
                                           const FeatureParams& params = {});

/// libsvm text: one stroke a line, `LABEL 1:f1 2:f2 ...`, LABEL the 1-based position of the
/// stroke's type in `classes` (throws ClassifyError for a type not in it).
std::string toLibsvmText(const std::vector<LabeledStroke>& strokes,
                         const std::vector<std::string>& classes);

/// The strokes of libsvm text whose labels are 1-based positions in `classes`. Indices must
/// rise within a line; missing ones are 0 (libsvm's sparse form); an index beyond the
/// feature count, a label outside classes or a non-finite value throws ClassifyError naming
/// `origin` and the line. `source` is set on every stroke.
std::vector<LabeledStroke> fromLibsvmText(const std::string& text,
                                          const std::vector<std::string>& classes,
                                          const std::string& origin, const std::string& source,
                                          const FeatureParams& params = {});

/// The build's corpus training set (written beside the default classifier):
/// $SHUFA_CORPUS_DATASET if set, else stroke-dataset.json in defaultClassifierPath()'s folder.
std::string defaultCorpusDatasetPath();

/// k-fold cross-validation split by character (core::foldOf): each fold trained without
/// probability estimates on the others and predicted; the counts of every fold together.
struct CrossValidation {
  int folds = 0;
  double accuracy = 0;
  ConfusionMatrix confusion;
};
/// `progress(done, total)` is called after each fold; `cancelled()` is asked before each and
/// stops with ClassifyError("cancelled"). Folds without test strokes are skipped; throws
/// ClassifyError for folds < 2 or when no fold can be trained.
CrossValidation crossValidate(const std::vector<LabeledStroke>& strokes, const SvmParams& params,
                              int folds, const std::function<void(int, int)>& progress = {},
                              const std::function<bool()>& cancelled = {});

/// The confusion matrix as {"classes": [...], "counts": [[...]]}, classes sorted.
nlohmann::json confusionJson(const ConfusionMatrix& matrix);

}  // namespace shufa::learn
