// Stroke order: which stroke a calligrapher writes first. A learned pairwise model says, for
// two strokes of a character, how likely the first precedes the second; the order is the
// ranking that agrees best with all pairs. Beside its trees the model recalls the characters
// it was trained on: strokes and parts in the same places as a known character's vote for
// that character's order. Trained on the corpus order of Jun Da ranks 1-3,500 only, in folds
// split by character so that benchmarks can hold characters out.
#pragma once

#include <opencv2/core.hpp>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/vocabulary.hpp"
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

/// A character whose writing order is known, as the order model recalls it: each stroke's
/// start, end, centroid and box in the character's unit frame (as pairFeatures normalizes),
/// in writing order.
struct Exemplar {
  struct Stroke {
    cv::Point2f start, end, centroid;
    cv::Rect2f box;
    int ink_piece = -1;  ///< Which connected piece of the character's ink holds it; -1 unknown.
  };
  std::string character;  ///< May be empty once loaded from a model file.
  int fold = 0;           ///< core::foldOf(character, folds) of the model that holds it.
  std::vector<Stroke> strokes;
};
/// The parts of a character a recursive XY cut of its strokes' boxes finds (widest gap
/// first, as pairFeatures cuts): every piece of two or more strokes below the whole, as
/// stroke indices. 好 gives 女 and 子, and whatever either splits into.
std::vector<std::vector<int>> cutParts(const std::vector<cv::Rect2d>& boxes);

/// The strokes given, in the order given, as an exemplar.
Exemplar exemplarOf(const std::string& character, int fold,
                    const std::vector<StrokeShape>& strokes);

/// pairFeatures(strokes) and exemplarOf("", 0, strokes) at once, sharing the per-stroke
/// work both begin with: what the model needs of every character it orders.
struct ModelInput {
  std::vector<std::vector<std::vector<float>>> features;
  Exemplar exemplar;
};
ModelInput modelInput(const std::vector<StrokeShape>& strokes);

/// Two strokes match when their starts, ends and centroids all lie this close (unit frame).
constexpr double kRecallMatchDistance = 0.08;
/// The same within a part, in the part's own frame: looser, since a part is matched only
/// whole, one to one (chosen on Jun Da ranks 1-3,500, held out by fold; docs/algorithms.md).
constexpr double kRecallPartMatchDistance = 0.16;

/// Exemplars made ready for recall: besides each whole character, its parts (cutParts, the
/// strokes of each connected piece of ink, and the whole), each in its own box's unit frame,
/// filed by stroke count, so that 口 in 叫 is known wherever 口 stands.
class ExemplarIndex {
 public:
  struct Part {
    int exemplar = 0;                     ///< Index into exemplars().
    std::vector<Exemplar::Stroke> shape;  ///< In writing order, in the part's frame.
    cv::Point2f mean_centroid;            ///< Of shape's strokes.
  };
  /// A stroke of an exemplar: which exemplar, its writing rank there, and its centroid (kept
  /// here too, so that a scan of a cell rules out most strokes without leaving it).
  struct StrokeRef {
    int exemplar = 0, rank = 0;
    cv::Point2f centroid;
  };
  ExemplarIndex() = default;
  /// Throws OrderError for an exemplar of negative fold.
  explicit ExemplarIndex(std::vector<Exemplar> exemplars);
  const std::vector<Exemplar>& exemplars() const { return exemplars_; }
  /// One more than the highest fold of an exemplar (0 when there are none).
  int foldsNeeded() const { return folds_needed_; }
  /// Parts of exactly count strokes (empty when none), by mean_centroid.x.
  const std::vector<Part>& partsOf(size_t count) const;
  /// The exemplar strokes whose centroid may lie within kRecallMatchDistance of unit_point
  /// (a superset: the cells of a grid around it).
  template <typename Visit>
  void visitStrokesNear(cv::Point2f unit_point, Visit&& visit) const {
    const int cx = cellOf(unit_point.x), cy = cellOf(unit_point.y);
    for (int y = std::max(0, cy - 1); y <= std::min(kGridCells - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(kGridCells - 1, cx + 1); ++x) {
        for (const StrokeRef& ref : cells_[y * kGridCells + x]) visit(ref);
      }
    }
  }

 private:
  static constexpr int kGridCells = 14;  // cells of kRecallMatchDistance over the unit frame
  static int cellOf(float unit);
  std::vector<Exemplar> exemplars_;
  int folds_needed_ = 0;
  std::vector<std::vector<Part>> parts_by_count_;
  std::vector<std::vector<StrokeRef>> cells_;
};

/// The strokes of a part, in the unit frame of the part's own box.
std::vector<Exemplar::Stroke> inPartFrame(const std::vector<Exemplar::Stroke>& strokes,
                                          const std::vector<int>& part);

/// What the exemplars say about each pair of a query's strokes, kept apart by the
/// exemplars' fold so that a fold model can leave out the characters it must not know.
/// An exemplar votes on (a, b) when a and b each lie within kRecallMatchDistance (start, end
/// and centroid, unit frame) of two different of its strokes, with a weight that grows as
/// the cube of how many of the query's strokes it matches: a shared radical or component in
/// the same place says much, a lone stroke in the same place little. A part of the query
/// whose every stroke matches one of an exemplar's parts of as many strokes, both in their
/// own frames (within kRecallPartMatchDistance), votes the same way on the pairs within it.
struct PairRecall {
  std::vector<std::vector<std::vector<double>>> weight_first;  ///< [fold][a][b]: a before b.
};
/// Recalls over every exemplar except those of the character skip_character.
PairRecall recallPairs(const Exemplar& query, const ExemplarIndex& index, int folds,
                       const std::string& skip_character = "");

/// Evidence in [-1, 1] that a precedes b, from the exemplars outside leave_out_fold (< 0:
/// all): the weighted vote balance, damped where the total weight is small.
std::vector<std::vector<double>> recallEvidence(const PairRecall& recall, int leave_out_fold);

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

/// Boosted-tree pairwise order models, one per fold, and the training characters as
/// exemplars: a pair's log-odds are the trees' plus kRecallLogOdds times the recall evidence
/// of the exemplars the fold model may know. Thread-safe after construction.
class StrokeOrderModel {
 public:
  /// Trains one model per fold, each on the examples outside its fold; throws OrderError.
  static StrokeOrderModel train(const std::vector<OrderExample>& examples,
                                const OrderTrainParams& params = {});
  /// Reads a model written by save: the binary form (what the build makes and ships, read in
  /// milliseconds) or an OpenCV FileStorage file (.yml or .yml.gz, training's export).
  static StrokeOrderModel load(const std::filesystem::path& file);
  /// Writes the binary form to a .bin path, else YAML (a trained or YAML-read model only).
  void save(const std::filesystem::path& file) const;

  StrokeOrderModel(StrokeOrderModel&&) noexcept;
  StrokeOrderModel& operator=(StrokeOrderModel&&) noexcept;
  ~StrokeOrderModel();

  int folds() const;
  /// Characters of known order the model recalls (each with its fold); training sets the
  /// training characters. Replacing them changes no tree: a teacher's corrected order, or a
  /// new character, is known at once.
  const std::vector<Exemplar>& exemplars() const;
  void setExemplars(std::vector<Exemplar> exemplars);
  /// precedes[a][b]: probability that stroke a is written before stroke b. fold < 0 averages
  /// every fold's model; fold = k uses only the model that never saw fold k.
  std::vector<std::vector<double>> precedence(const std::vector<StrokeShape>& strokes,
                                              int fold = -1) const;
  /// The same computed by cv::ml's own trees (a trained or YAML-read model only): the
  /// reference precedence() is tested against.
  std::vector<std::vector<double>> precedenceByOpenCv(const std::vector<StrokeShape>& strokes,
                                                      int fold = -1) const;
  /// The stroke indices in writing order (see precedence for fold).
  std::vector<int> order(const std::vector<StrokeShape>& strokes, int fold = -1) const;

 private:
  StrokeOrderModel();
  static StrokeOrderModel loadYaml(const std::filesystem::path& file);
  static StrokeOrderModel loadBinary(const std::filesystem::path& file);
  std::vector<std::vector<double>> precedenceBy(const std::vector<StrokeShape>& strokes, int fold,
                                                bool by_opencv) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Weight of the recall evidence against the trees' log-odds (chosen on Jun Da ranks
/// 1-3,500, held out by fold; docs/benchmarks.md).
constexpr double kRecallLogOdds = 16.0;

/// The ranking that agrees best with pairwise precedence probabilities: by wins, then
/// improved by moving single strokes while the agreement grows.
std::vector<int> rankByPrecedence(const std::vector<std::vector<double>>& precedes);

/// The strokes turned by angle_rad about the centre of their frame (masks nearest-pixel).
std::vector<StrokeShape> turnedShapes(const std::vector<StrokeShape>& strokes, double angle_rad);

/// The strokes of a decomposition as the model sees them (working frame).
std::vector<StrokeShape> shapesOf(const decompose::DecompositionResult& result);

/// Page turns from this on are undone before ordering (0.5 deg; a grid's turn reads within
/// about as much, docs/algorithms.md "Turned pages").
constexpr double kMinDeskewRad = 0.0087;

/// Sorts result.strokes into writing order: by the model (fold as in precedence), or by
/// readingOrder when model is null. Strokes of a photo whose grid is turned
/// (result.page_skew_rad) are ordered as if turned back.
void orderStrokes(decompose::DecompositionResult& result, const StrokeOrderModel* model,
                  int fold = -1);

/// The shipped model: SHUFA_ORDER_MODEL if set, else the build's binary form
/// data/stroke-order.bin, else the committed assets/models/stroke-order.yml.gz.
std::filesystem::path defaultModelPath();

}  // namespace shufa::order
