// One fold's boosted trees as plain arrays: what cv::ml::Boost predicts, without cv::ml's
// model objects, so that the order model loads from a binary file in milliseconds.
#pragma once

#include <opencv2/ml.hpp>

#include <vector>

#include "core/binary_file.hpp"

namespace shufa::order::detail {

struct BoostedTrees {
  /// An inner node sends features[feature] <= threshold left, else right; a leaf
  /// (feature < 0) holds value. Children come after their parent.
  struct Node {
    int feature = -1;
    float threshold = 0;
    int left = -1;
    int right = -1;
    double value = 0;
  };
  std::vector<Node> nodes;
  std::vector<int> roots;
  /// What cv::ml reads in place of a missing value (FLT_MAX), per feature.
  std::vector<float> missing_substitute;

  /// cv::ml::Boost::predict with RAW_OUTPUT | PREDICT_SUM: the leaves' values summed in
  /// double, as a float.
  float sum(const float* features) const;

  /// The trees of a trained or loaded model over `features` ordered features; throws
  /// std::invalid_argument for what the plain form cannot hold (categorical or inversed
  /// splits, surrogates).
  static BoostedTrees fromOpenCv(const cv::ml::Boost& model, int features);

  void write(core::BinaryWriter& out) const;
  /// Reads what write wrote and checks every index; throws core::BinaryFormatError.
  static BoostedTrees read(core::BinaryReader& in, int features);
};

}  // namespace shufa::order::detail
