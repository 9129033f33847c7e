// Boosted trees over plain arrays, from cv::ml and to and from the binary model file.
#include "order/boosted_trees.hpp"

#include <cfloat>
#include <optional>
#include <stdexcept>
#include <string>

namespace shufa::order::detail {
namespace {

/// Why `trees` cannot be walked safely (a root or child out of range, a child before its
/// parent, which could loop, a feature beyond `features`), or nothing.
std::optional<std::string> shapeProblem(const BoostedTrees& trees, int features) {
  const int count = static_cast<int>(trees.nodes.size());
  for (int root : trees.roots) {
    if (root < 0 || root >= count) return "a tree root out of range";
  }
  for (int i = 0; i < count; ++i) {
    const BoostedTrees::Node& node = trees.nodes[i];
    if (node.feature >= features ||
        (node.feature >= 0 &&
         (node.left <= i || node.right <= i || node.left >= count || node.right >= count))) {
      return "tree node " + std::to_string(i) + " is malformed";
    }
  }
  return std::nullopt;
}

}  // namespace

float BoostedTrees::sum(const float* features) const {
  double total = 0;
  for (int root : roots) {
    int at = root;
    while (nodes[at].feature >= 0) {
      const Node& node = nodes[at];
      float value = features[node.feature];
      if (value == FLT_MAX) value = missing_substitute[node.feature];
      at = value <= node.threshold ? node.left : node.right;
    }
    total += nodes[at].value;
  }
  return static_cast<float>(total);
}

BoostedTrees BoostedTrees::fromOpenCv(const cv::ml::Boost& model, int features) {
  if (!model.getSubsets().empty()) throw std::invalid_argument("boosted trees: categorical splits");
  const auto& nodes = model.getNodes();
  const auto& splits = model.getSplits();
  BoostedTrees trees;
  trees.roots = model.getRoots();
  // cv::ml's models trained without missing values store 0 for every feature.
  trees.missing_substitute.assign(features, 0.f);
  for (size_t i = 0; i < nodes.size(); ++i) {
    const auto& node = nodes[i];
    Node out;
    out.value = node.value;
    if (node.split >= 0) {
      const auto& split = splits[node.split];
      if (split.inversed || split.varIdx < 0 || split.varIdx >= features) {
        throw std::invalid_argument("boosted trees: node " + std::to_string(i) +
                                    " has a split the plain form cannot hold");
      }
      out.feature = split.varIdx;
      out.threshold = split.c;
      out.left = node.left;
      out.right = node.right;
    }
    trees.nodes.push_back(out);
  }
  if (const auto problem = shapeProblem(trees, features))
    throw std::invalid_argument("boosted trees: " + *problem);
  return trees;
}

void BoostedTrees::write(core::BinaryWriter& out) const {
  out.array(nodes);
  out.array(roots);
  out.array(missing_substitute);
}

BoostedTrees BoostedTrees::read(core::BinaryReader& in, int features) {
  constexpr uint64_t kMaxNodes = 1u << 24;
  BoostedTrees trees;
  trees.nodes = in.array<Node>(kMaxNodes);
  trees.roots = in.array<int>(kMaxNodes);
  trees.missing_substitute = in.array<float>(static_cast<uint64_t>(features));
  if (trees.roots.empty() || static_cast<int>(trees.missing_substitute.size()) != features) {
    throw core::BinaryFormatError("boosted trees without trees or substitutes");
  }
  if (const auto problem = shapeProblem(trees, features)) throw core::BinaryFormatError(*problem);
  return trees;
}

}  // namespace shufa::order::detail
