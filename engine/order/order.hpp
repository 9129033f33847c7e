// Stroke order: which stroke a calligrapher writes first. A learned pairwise model says, for
// two strokes of a character, how likely the first precedes the second; the order is the
// ranking that agrees best with all pairs. Trained on the corpus order of Jun Da ranks
// 1-3,500 only, in folds split by character so that benchmarks can hold characters out.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "decompose/decompose.hpp"

namespace shufa::order {

/// Model files missing or malformed, or bad training data; the message says which.
class OrderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One stroke as the order model sees it; all strokes of a character share one frame.
struct StrokeShape {
  cv::Mat mask;                       ///< CV_8U, nonzero = ink of this stroke.
  std::vector<cv::Point2d> skeleton;  ///< Pixels, from the writing start to the end.
};

/// Features of the ordered pair (a, b) of a character's strokes; kPairFeatureCount values,
/// positions normalized to the character's ink box so that any frame gives the same. Besides
/// each stroke's shape and place: how the two lie to each other, whether one is the centre
/// line of the other and its mirror image, and how a recursive XY cut of the strokes' boxes
/// first separates them (a character's parts before the strokes within them).
constexpr int kPairFeatureCount = 61;
/// features[a][b] is the row for (a, b); the diagonal is left empty.
std::vector<std::vector<std::vector<float>>> pairFeatures(const std::vector<StrokeShape>& strokes);

/// The reading-order rule without a model: rows by the top of each stroke (the character's
/// height cut into 8 fixed bands from its top), left to right within a row.
std::vector<int> readingOrder(const std::vector<StrokeShape>& strokes);

/// Training settings; the defaults are those of the shipped model.
struct OrderTrainParams {
  int folds = 5;       ///< Models, each trained without one fold of the characters.
  int trees = 100;     ///< Boosted trees per model.
  int tree_depth = 6;  ///< Depth of each tree.
  int threads = 1;     ///< Fold models trained at once.
};

/// A character's strokes in ground-truth writing order, for training.
struct OrderExample {
  std::string character;
  std::vector<StrokeShape> strokes;
};

/// Fold of a character (0 .. folds-1): a stable hash of its UTF-8 bytes, so that the folds
/// are the same on every run and machine.
int foldOf(const std::string& character, int folds);

/// Boosted-tree pairwise order models, one per fold. Thread-safe after construction.
class StrokeOrderModel {
 public:
  /// Trains one model per fold, each on the examples outside its fold; throws OrderError.
  static StrokeOrderModel train(const std::vector<OrderExample>& examples,
                                const OrderTrainParams& params = {});
  /// Reads a model written by save (an OpenCV FileStorage file, .yml or .yml.gz).
  static StrokeOrderModel load(const std::filesystem::path& file);
  void save(const std::filesystem::path& file) const;

  StrokeOrderModel(StrokeOrderModel&&) noexcept;
  StrokeOrderModel& operator=(StrokeOrderModel&&) noexcept;
  ~StrokeOrderModel();

  int folds() const;
  /// precedes[a][b]: probability that stroke a is written before stroke b. fold < 0 averages
  /// every fold's model; fold = k uses only the model that never saw fold k.
  std::vector<std::vector<double>> precedence(const std::vector<StrokeShape>& strokes,
                                              int fold = -1) const;
  /// The stroke indices in writing order (see precedence for fold).
  std::vector<int> order(const std::vector<StrokeShape>& strokes, int fold = -1) const;

 private:
  StrokeOrderModel();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The ranking that agrees best with pairwise precedence probabilities: by wins, then
/// improved by moving single strokes while the agreement grows.
std::vector<int> rankByPrecedence(const std::vector<std::vector<double>>& precedes);

/// The strokes of a decomposition as the model sees them (working frame).
std::vector<StrokeShape> shapesOf(const decompose::DecompositionResult& result);

/// Sorts result.strokes into writing order: by the model (fold as in precedence), or by
/// readingOrder when model is null.
void orderStrokes(decompose::DecompositionResult& result, const StrokeOrderModel* model,
                  int fold = -1);

/// The shipped model: SHUFA_ORDER_MODEL if set, else assets/models/stroke-order.yml.gz.
std::filesystem::path defaultModelPath();

}  // namespace shufa::order
