// libsvm's C-SVC prediction with probabilities (svm_predict_probability), computed with the
// RBF kernel of a stroke against every support vector at once: the same decision values,
// the same pairwise coupling, several times faster than libsvm's node-by-node kernel.
#pragma once

#include <Eigen/Dense>

#include <vector>

struct svm_model;

namespace shufa::learn::detail {

class RbfPredictor {
 public:
  /// Copies what prediction needs out of `model` (an RBF C-SVC with probability estimates
  /// and at least 3 classes, features 1..dimensions); usable() is false for any other.
  RbfPredictor(const svm_model& model, int dimensions);
  bool usable() const { return usable_; }

  /// svm_predict_values of each stroke (its features, `dimensions` of them): one decision
  /// value per class pair (i < j, row-major).
  std::vector<std::vector<double>> decisionValues(
      const std::vector<std::vector<double>>& strokes) const;
  /// svm_predict_probability of each stroke: fills `probabilities` (one list per stroke, one
  /// entry per class in libsvm's class order) and returns each most probable class's label.
  /// Strokes predicted together share the work on the support vectors.
  std::vector<int> predictProbability(const std::vector<std::vector<double>>& strokes,
                                      std::vector<std::vector<double>>& probabilities) const;

 private:
  bool usable_ = false;
  double gamma_ = 0;
  int classes_ = 0;
  Eigen::MatrixXd support_;        ///< vectors x dimensions, one support vector per row
  Eigen::VectorXd support_norm2_;  ///< |sv|^2 of each
  Eigen::MatrixXd coefficients_;   ///< (classes - 1) x vectors: libsvm's sv_coef
  std::vector<int> start_, count_, labels_;
  std::vector<double> rho_, prob_a_, prob_b_;
};

}  // namespace shufa::learn::detail
