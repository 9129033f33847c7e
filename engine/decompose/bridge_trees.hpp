// The learned check of candidate bridges: regression trees over a bridge's geometry, trained
// on the ground-truth strokes of Jun Da ranks 1-3,500 (`shufa train bridges`) and compiled
// into the library, so that decompose() needs no model file.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace shufa::decompose {

/// Numbers describing one candidate bridge; bridgeCandidates (steps.hpp) computes them and
/// docs/algorithms.md lists them.
constexpr int kBridgeFeatureCount = 31;
using BridgeFeatures = std::array<float, kBridgeFeatureCount>;

/// One tree node: an inner node sends features[feature] <= threshold to left, else right;
/// a leaf (feature < 0) holds value.
struct TreeNode {
  int feature = -1;
  float threshold = 0;
  int left = -1;
  int right = -1;
  float value = 0;
};

/// Regression trees stored end to end, grouped in folds: fold f's trees were trained
/// without the characters of fold f (core::foldOf), so benchmarks can hold them out.
struct TreeEnsemble {
  std::vector<TreeNode> nodes;
  std::vector<int> roots;       ///< First node of each tree.
  std::vector<int> fold_begin;  ///< fold f's trees are roots[fold_begin[f] .. fold_begin[f+1]).

  int folds() const { return fold_begin.empty() ? 0 : static_cast<int>(fold_begin.size()) - 1; }
  /// Mean leaf value over fold's trees; fold < 0 averages every fold. Throws
  /// std::out_of_range for a fold the ensemble lacks.
  double predict(const float* features, int fold = -1) const;
};

/// The ensemble compiled into the library (bridge_trees_data.inc).
const TreeEnsemble& shippedBridgeTrees();

/// Probability that a candidate bridge separates two strokes, by the shipped trees.
inline double bridgeProbability(const BridgeFeatures& features, int fold = -1) {
  return shippedBridgeTrees().predict(features.data(), fold);
}

/// Training rows: features, 0/1 label and the fold of the character they came from.
struct BridgeExample {
  BridgeFeatures features{};
  int label = 0;
  int fold = 0;
};

struct BridgeTrainParams {
  int folds = 5;
  int trees = 20;        ///< Per fold.
  int max_depth = 8;     ///< Each level deeper about doubles the compiled-in source.
  int min_samples = 40;  ///< A node with fewer examples is not split.
};

/// cv::ml random regression forests, one per fold, on the examples outside it; throws
/// std::invalid_argument when a fold has nothing to train on.
TreeEnsemble trainBridgeTrees(const std::vector<BridgeExample>& examples,
                              const BridgeTrainParams& params = {});

/// C++ source of the ensemble, in the form bridge_trees_data.inc takes.
std::string ensembleSource(const TreeEnsemble& ensemble, const std::string& comment);

}  // namespace shufa::decompose
