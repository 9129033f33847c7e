#include "learn/rbf_predictor.hpp"

#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>

namespace shufa::learn::detail {

RbfPredictor::RbfPredictor(const svm_model& model, int dimensions) {
  if (model.param.svm_type != C_SVC || model.param.kernel_type != RBF || model.nr_class < 3 ||
      !model.probA || !model.probB || !model.nSV || !model.label || dimensions < 1) {
    return;
  }
  gamma_ = model.param.gamma;
  classes_ = model.nr_class;
  const int vectors = model.l;
  support_ = Eigen::MatrixXd::Zero(vectors, dimensions);
  for (int v = 0; v < vectors; ++v) {
    for (const svm_node* node = model.SV[v]; node->index != -1; ++node) {
      if (node->index < 1 || node->index > dimensions) return;  // not this feature layout
      support_(v, node->index - 1) = node->value;
    }
  }
  coefficients_.resize(classes_ - 1, vectors);
  for (int c = 0; c < classes_ - 1; ++c) {
    for (int v = 0; v < vectors; ++v) coefficients_(c, v) = model.sv_coef[c][v];
  }
  const int pairs = classes_ * (classes_ - 1) / 2;
  rho_.assign(model.rho, model.rho + pairs);
  prob_a_.assign(model.probA, model.probA + pairs);
  prob_b_.assign(model.probB, model.probB + pairs);
  labels_.assign(model.label, model.label + classes_);
  count_.assign(model.nSV, model.nSV + classes_);
  start_.assign(classes_, 0);
  for (int c = 1; c < classes_; ++c) start_[c] = start_[c - 1] + count_[c - 1];
  support_norm2_ = support_.rowwise().squaredNorm();
  usable_ = start_.back() + count_.back() == vectors;
}

std::vector<std::vector<double>> RbfPredictor::decisionValues(
    const std::vector<std::vector<double>>& strokes) const {
  const Eigen::Index count = static_cast<Eigen::Index>(strokes.size());
  Eigen::MatrixXd x(support_.cols(), count);
  for (Eigen::Index s = 0; s < count; ++s) {
    for (Eigen::Index d = 0; d < support_.cols(); ++d) x(d, s) = strokes[s][d];
  }
  // |x - sv|^2 = |sv|^2 + |x|^2 - 2 sv.x for every support vector and stroke at once; the
  // rounding this adds is absolute, about 1e-15, far below what the 1e-9 check allows.
  Eigen::MatrixXd distance = -2.0 * (support_ * x);
  distance.colwise() += support_norm2_;
  distance.rowwise() += x.colwise().squaredNorm();
  const Eigen::MatrixXd kernel = (-gamma_ * distance.array().max(0.0)).exp().matrix();
  // blocks[b](c, s): coefficient row c against class b's support vectors, for stroke s.
  std::vector<Eigen::MatrixXd> blocks(classes_);
  for (int b = 0; b < classes_; ++b) {
    blocks[b] =
        coefficients_.middleCols(start_[b], count_[b]) * kernel.middleRows(start_[b], count_[b]);
  }
  std::vector<std::vector<double>> values(strokes.size());
  for (Eigen::Index s = 0; s < count; ++s) {
    values[s].reserve(rho_.size());
    int pair = 0;
    for (int i = 0; i < classes_; ++i) {
      for (int j = i + 1; j < classes_; ++j)
        values[s].push_back(blocks[i](j - 1, s) + blocks[j](i, s) - rho_[pair++]);
    }
  }
  return values;
}

namespace {

double sigmoidPredict(double decision_value, double a, double b) {
  const double f = decision_value * a + b;
  return f >= 0 ? std::exp(-f) / (1.0 + std::exp(-f)) : 1.0 / (1 + std::exp(f));
}

/// Method 2 of Wu, Lin and Weng (2004), as libsvm 3.24 iterates it.
void coupledProbabilities(int k, const std::vector<std::vector<double>>& r,
                          std::vector<double>& p) {
  const int max_iter = std::max(100, k);
  const double eps = 0.005 / k;
  std::vector<std::vector<double>> q(k, std::vector<double>(k, 0));
  std::vector<double> qp(k);
  p.assign(k, 1.0 / k);
  for (int t = 0; t < k; ++t) {
    q[t][t] = 0;
    for (int j = 0; j < t; ++j) {
      q[t][t] += r[j][t] * r[j][t];
      q[t][j] = q[j][t];
    }
    for (int j = t + 1; j < k; ++j) {
      q[t][t] += r[j][t] * r[j][t];
      q[t][j] = -r[j][t] * r[t][j];
    }
  }
  for (int iter = 0; iter < max_iter; ++iter) {
    double pqp = 0;
    for (int t = 0; t < k; ++t) {
      qp[t] = 0;
      for (int j = 0; j < k; ++j) qp[t] += q[t][j] * p[j];
      pqp += p[t] * qp[t];
    }
    double max_error = 0;
    for (int t = 0; t < k; ++t) max_error = std::max(max_error, std::fabs(qp[t] - pqp));
    if (max_error < eps) break;
    for (int t = 0; t < k; ++t) {
      const double diff = (-qp[t] + pqp) / q[t][t];
      p[t] += diff;
      pqp = (pqp + diff * (diff * q[t][t] + 2 * qp[t])) / (1 + diff) / (1 + diff);
      for (int j = 0; j < k; ++j) {
        qp[j] = (qp[j] + diff * q[t][j]) / (1 + diff);
        p[j] /= (1 + diff);
      }
    }
  }
}

}  // namespace

std::vector<int> RbfPredictor::predictProbability(
    const std::vector<std::vector<double>>& strokes,
    std::vector<std::vector<double>>& probabilities) const {
  const auto values = decisionValues(strokes);
  constexpr double kMinProbability = 1e-7;
  std::vector<int> labels;
  probabilities.assign(strokes.size(), {});
  std::vector<std::vector<double>> pairwise(classes_, std::vector<double>(classes_, 0));
  for (size_t s = 0; s < strokes.size(); ++s) {
    int pair = 0;
    for (int i = 0; i < classes_; ++i) {
      for (int j = i + 1; j < classes_; ++j, ++pair) {
        pairwise[i][j] =
            std::min(std::max(sigmoidPredict(values[s][pair], prob_a_[pair], prob_b_[pair]),
                              kMinProbability),
                     1 - kMinProbability);
        pairwise[j][i] = 1 - pairwise[i][j];
      }
    }
    coupledProbabilities(classes_, pairwise, probabilities[s]);
    int best = 0;
    for (int c = 1; c < classes_; ++c)
      if (probabilities[s][c] > probabilities[s][best]) best = c;
    labels.push_back(labels_[best]);
  }
  return labels;
}

}  // namespace shufa::learn::detail
