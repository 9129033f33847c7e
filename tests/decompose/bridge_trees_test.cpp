// The learned bridge check's trees: what cv::ml learnt survives the export to plain arrays,
// each fold's trees never see that fold, and the shipped trees are well formed.
#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "decompose/bridge_trees.hpp"
#include "decompose/decompose.hpp"

namespace shufa::decompose {
namespace {

/// A rule that needs two splits: feature 0 high unless feature 3 is high too.
int twoFeatureRule(const BridgeFeatures& f) { return (f[0] > 0.5) != (f[3] > 0.7); }

std::vector<BridgeExample> ruleExamples(int count, int folds, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> uniform(0, 1);
  std::vector<BridgeExample> examples(count);
  for (int i = 0; i < count; ++i) {
    for (float& value : examples[i].features) value = uniform(random);
    examples[i].label = twoFeatureRule(examples[i].features);
    examples[i].fold = i % folds;
  }
  return examples;
}

BridgeTrainParams smallForest(int folds) {
  BridgeTrainParams params;
  params.folds = folds;
  params.trees = 8;
  params.max_depth = 5;
  params.min_samples = 5;
  return params;
}

TEST(BridgeTrees, ExportedTreesPredictWhatTheyLearnt) {
  const TreeEnsemble trees = trainBridgeTrees(ruleExamples(3000, 3, 1), smallForest(3));
  ASSERT_EQ(trees.folds(), 3);
  int correct = 0;
  const auto fresh = ruleExamples(500, 1, 2);
  for (const auto& example : fresh) {
    const double p = trees.predict(example.features.data());
    ASSERT_GE(p, 0.0);
    ASSERT_LE(p, 1.0);
    correct += (p >= 0.5) == (example.label == 1);
  }
  EXPECT_GT(correct, 0.9 * fresh.size());
}

TEST(BridgeTrees, EachFoldsTreesNeverSawThatFold) {
  // Fold 0 contradicts the rule the other folds follow: only trees that trained on it waver.
  auto examples = ruleExamples(3000, 3, 3);
  for (auto& example : examples) {
    if (example.fold == 0) example.label = 1 - example.label;
  }
  BridgeTrainParams params = smallForest(3);
  params.trees = 40;  // one fold's trees alone must learn the rule well
  const TreeEnsemble trees = trainBridgeTrees(examples, params);
  std::vector<int> correct(3, 0);
  const auto fresh = ruleExamples(500, 1, 7);
  for (const auto& example : fresh) {
    for (int fold = 0; fold < 3; ++fold) {
      correct[fold] +=
          (trees.predict(example.features.data(), fold) >= 0.5) == (example.label == 1);
    }
  }
  // cv::ml's random feature choice depends on what ran before: measured 83-96% for fold 0's
  // trees, 50% for the others.
  EXPECT_GT(correct[0], 0.75 * fresh.size());
  EXPECT_LT(correct[1], correct[0] - 0.1 * fresh.size());
  EXPECT_LT(correct[2], correct[0] - 0.1 * fresh.size());
}

TEST(BridgeTrees, UnknownFoldsAndTooFewExamplesAreRefused) {
  const TreeEnsemble trees = trainBridgeTrees(ruleExamples(600, 2, 4), smallForest(2));
  BridgeFeatures any{};
  EXPECT_THROW(trees.predict(any.data(), 2), std::out_of_range);
  EXPECT_THROW(trainBridgeTrees(ruleExamples(6, 2, 5), smallForest(2)), std::invalid_argument);
}

TEST(BridgeTrees, SourceHoldsEveryNodeAndTree) {
  const TreeEnsemble trees = trainBridgeTrees(ruleExamples(600, 2, 6), smallForest(2));
  const std::string source = ensembleSource(trees, "test");
  size_t rows = 0;
  for (size_t at = source.find("\n{"); at != std::string::npos; at = source.find("\n{", at + 1)) {
    ++rows;
  }
  EXPECT_EQ(rows, trees.nodes.size());
  EXPECT_NE(source.find("kBridgeTreeRoots"), std::string::npos);
  EXPECT_NE(source.find("kBridgeFoldBegin[] = {0," + std::to_string(trees.fold_begin[1]) + "," +
                        std::to_string(trees.fold_begin[2]) + ",}"),
            std::string::npos);
}

TEST(BridgeTrees, DecomposeRefusesAFoldTheCheckLacks) {
  cv::Mat image(160, 160, CV_8U, cv::Scalar(255));
  cv::rectangle(image, cv::Rect(20, 74, 120, 12), cv::Scalar(0), cv::FILLED);
  cv::rectangle(image, cv::Rect(74, 20, 12, 120), cv::Scalar(0), cv::FILLED);
  DecomposeParams params;
  params.bridges.bridge_model_fold = shippedBridgeTrees().folds();
  EXPECT_THROW(decompose(image, params), DecomposeError);
  params.bridges.bridge_model_fold = 0;
  EXPECT_EQ(decompose(image, params).strokes.size(), 2u);
}

TEST(BridgeTrees, ShippedTreesAreWellFormed) {
  const TreeEnsemble& trees = shippedBridgeTrees();
  ASSERT_EQ(trees.folds(), 5);
  for (const TreeNode& node : trees.nodes) {
    if (node.feature < 0) continue;
    ASSERT_LT(node.feature, kBridgeFeatureCount);
    ASSERT_GT(node.left, 0);
    ASSERT_LT(node.left, static_cast<int>(trees.nodes.size()));
    ASSERT_LT(node.right, static_cast<int>(trees.nodes.size()));
  }
  for (int fold = 0; fold < trees.folds(); ++fold) {
    EXPECT_LT(trees.fold_begin[fold], trees.fold_begin[fold + 1]) << "fold " << fold;
  }
}

}  // namespace
}  // namespace shufa::decompose
