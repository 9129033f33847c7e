// Stroke classification (Section II-E): a libsvm C-SVC with an RBF kernel over the
// 15-point representation of a stroke, for the paper's five classes or cnchar's full
// taxonomy of stroke names.
#pragma once

#include <opencv2/core.hpp>

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/vocabulary.hpp"
#include "decompose/decompose.hpp"

namespace shufa::learn {

class ClassifyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Training stopped because its caller asked it to (not a failure).
class TrainingCancelled : public ClassifyError {
 public:
  TrainingCancelled() : ClassifyError("cancelled") {}
};

/// Which label set a classifier or data set uses.
enum class LabelSet { kPaper, kFull };
const char* labelSetName(LabelSet set);
LabelSet parseLabelSet(const std::string& name);  ///< "five" or "full"; throws ClassifyError

/// Features of a stroke from its points in the 160 x 160 working frame (the character's ink
/// scaled so that its longer side spans 144 px), start to end: the 15 equidistant points of
/// Eq. 5 taken relative to the first, divided by `scale_px`, so 28 numbers.
struct FeatureParams {
  int points = 15;
  double scale_px = 144;  ///< One character's extent is 1.
};
std::vector<double> strokeFeatures(const std::vector<cv::Point2d>& points_working,
                                   const FeatureParams& params = {});
/// The same for a decomposed stroke (its working-frame skeleton, oriented start to end).
std::vector<double> strokeFeatures(const decompose::Stroke& stroke,
                                   const FeatureParams& params = {});

/// A stroke with its type, for training and evaluation.
struct LabeledStroke {
  std::vector<double> features;
  std::string type;       ///< cnchar name ("横", "横撇|横钩") or a five-class name
  std::string character;  ///< the character it came from (for splits), may be empty
  std::string source;     ///< "median", "decomposed", "gesture", "teacher"
};

/// Keeps the strokes of the label set, each under that set's name (five: the paperClassOf
/// name, strokes of other types dropped; full: the cnchar name as it is).
std::vector<LabeledStroke> withLabels(const std::vector<LabeledStroke>& strokes, LabelSet set);

/// libsvm C-SVC, RBF kernel. Defaults are the paper's C = 1, gamma = 0.04.
struct SvmParams {
  double c = 1;
  double gamma = 0.04;
  bool probability = true;  ///< Train probability estimates (libsvm -b 1): slower to train.
  double cache_mb = 200;
  double tolerance = 1e-3;
};

/// One prediction: the type, its probability, and every class's probability (best first).
struct Prediction {
  std::string type;
  double confidence = 0;  ///< Probability of `type`; 1 when the model has no estimates.
  std::vector<std::pair<std::string, double>> probabilities;
};

/// A trained classifier. Thread-safe to predict from; move-only.
class StrokeClassifier {
 public:
  /// Trains on the strokes (at least two classes); throws ClassifyError otherwise.
  static StrokeClassifier train(const std::vector<LabeledStroke>& strokes,
                                const SvmParams& params = {}, LabelSet set = LabelSet::kFull);
  /// Reads a model written by save(), in either form; throws ClassifyError naming the file.
  static StrokeClassifier load(const std::string& path);
  /// Writes the binary form to a .bin path (read in milliseconds), else shufa's libsvm text.
  void save(const std::string& path) const;

  StrokeClassifier(StrokeClassifier&&) noexcept;
  StrokeClassifier& operator=(StrokeClassifier&&) noexcept;
  ~StrokeClassifier();

  /// The type of a stroke with every class's probability: libsvm's svm_predict_probability,
  /// computed with the kernel against all support vectors at once (learn/rbf_predictor.hpp).
  Prediction predict(const std::vector<double>& features) const;
  /// predict() of each stroke, the strokes sharing the work on the support vectors.
  std::vector<Prediction> predictAll(const std::vector<std::vector<double>>& strokes) const;
  /// The same by libsvm itself, node by node: the reference predict() is tested against.
  Prediction predictByLibsvm(const std::vector<double>& features) const;
  const std::vector<std::string>& classes() const { return classes_; }
  LabelSet labelSet() const { return set_; }
  const FeatureParams& featureParams() const { return features_; }
  int supportVectors() const;

 private:
  struct Model;
  StrokeClassifier(std::unique_ptr<Model> model, std::vector<std::string> classes, LabelSet set,
                   const FeatureParams& features);
  static StrokeClassifier loadBinary(const std::string& path);
  void saveBinary(const std::string& path) const;
  std::unique_ptr<Model> model_;
  std::vector<std::string> classes_;
  LabelSet set_ = LabelSet::kFull;
  FeatureParams features_;
};

/// Every stroke of a decomposition classified, in the result's stroke order.
std::vector<Prediction> classifyStrokes(const decompose::DecompositionResult& result,
                                        const StrokeClassifier& classifier);

/// The classifier the build trains from the corpus: $SHUFA_CLASSIFIER_MODEL if set, else
/// the build's data/stroke-classifier.bin, else its text form data/stroke-classifier.model.
std::string defaultClassifierPath();

/// Counts of (truth, predicted) over a set of strokes.
struct ConfusionMatrix {
  std::vector<std::string> classes;
  std::vector<std::vector<long>> counts;  ///< counts[truth][predicted]
  void add(const std::string& truth, const std::string& predicted);
  long total() const;
  double accuracy() const;
  /// Share of the class's strokes predicted as it; nullopt when it has none.
  std::optional<double> recall(const std::string& type) const;
};

/// Predicts every stroke and counts the results.
ConfusionMatrix evaluate(const StrokeClassifier& classifier,
                         const std::vector<LabeledStroke>& strokes);

/// Grid search over (C, gamma) with k-fold cross-validation split by character
/// (core::foldOf), as libsvm's guide does over exponents of 2. Probability estimates are
/// not trained during the search.
struct GridSearchParams {
  std::vector<double> log2_c = {-1, 1, 3, 5, 7};
  std::vector<double> log2_gamma = {-3, -1, 1, 3, 5};
  int folds = 5;
  int threads = 1;
};
struct GridPoint {
  double c = 0, gamma = 0, accuracy = 0;
};
struct GridSearchResult {
  GridPoint best;
  std::vector<GridPoint> grid;
};
GridSearchResult gridSearch(const std::vector<LabeledStroke>& strokes,
                            const GridSearchParams& params, SvmParams base = {});

}  // namespace shufa::learn
