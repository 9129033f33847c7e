// Boosted-tree pairwise order models (OpenCV ml) and the ranking they induce.
#include <opencv2/ml.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numeric>

#include "order/order.hpp"

#include "math/parallel.hpp"

namespace shufa::order {

struct StrokeOrderModel::Impl {
  std::vector<cv::Ptr<cv::ml::Boost>> models;  // models[k] never saw fold k
};

StrokeOrderModel::StrokeOrderModel() : impl_(std::make_unique<Impl>()) {}
StrokeOrderModel::StrokeOrderModel(StrokeOrderModel&&) noexcept = default;
StrokeOrderModel& StrokeOrderModel::operator=(StrokeOrderModel&&) noexcept = default;
StrokeOrderModel::~StrokeOrderModel() = default;

int foldOf(const std::string& character, int folds) {
  // FNV-1a: stable across runs, compilers and machines, unlike std::hash.
  std::uint32_t hash = 2166136261u;
  for (unsigned char c : character) hash = (hash ^ c) * 16777619u;
  return static_cast<int>(hash % static_cast<std::uint32_t>(std::max(1, folds)));
}

namespace {

/// Both orders of every pair, labelled +1 when the first stroke is written first.
void appendPairs(const OrderExample& example, cv::Mat* samples, std::vector<int>* labels) {
  const auto features = pairFeatures(example.strokes);
  for (size_t a = 0; a < features.size(); ++a) {
    for (size_t b = 0; b < features.size(); ++b) {
      if (a == b) continue;
      samples->push_back(cv::Mat(features[a][b], true).reshape(1, 1));
      labels->push_back(a < b ? 1 : -1);
    }
  }
}

cv::Ptr<cv::ml::Boost> trainOne(const std::vector<const OrderExample*>& examples,
                                const OrderTrainParams& params) {
  cv::Mat samples;
  std::vector<int> labels;
  for (const auto* example : examples) appendPairs(*example, &samples, &labels);
  if (samples.rows == 0) throw OrderError("stroke order training: no stroke pairs");
  auto model = cv::ml::Boost::create();
  model->setBoostType(cv::ml::Boost::REAL);
  model->setWeakCount(params.trees);
  model->setMaxDepth(params.tree_depth);
  model->setWeightTrimRate(0.95);
  model->setUseSurrogates(false);
  model->train(cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, cv::Mat(labels, true)));
  return model;
}

}  // namespace

StrokeOrderModel StrokeOrderModel::train(const std::vector<OrderExample>& examples,
                                         const OrderTrainParams& params) {
  if (params.folds < 2) throw OrderError("stroke order training: need at least 2 folds");
  if (params.trees < 1 || params.tree_depth < 1) {
    throw OrderError("stroke order training: trees and tree_depth must be positive");
  }
  StrokeOrderModel result;
  result.impl_->models.resize(params.folds);
  math::parallelFor(static_cast<size_t>(params.folds), params.threads, [&](size_t fold) {
    std::vector<const OrderExample*> training;
    for (const auto& example : examples) {
      if (foldOf(example.character, params.folds) != static_cast<int>(fold)) {
        training.push_back(&example);
      }
    }
    result.impl_->models[fold] = trainOne(training, params);
  });
  return result;
}

StrokeOrderModel StrokeOrderModel::load(const std::filesystem::path& file) {
  // Checked here because OpenCV would also log its own complaint to stderr.
  if (!std::ifstream(file).good()) {
    throw OrderError("stroke order model " + file.string() + ": cannot be read");
  }
  cv::FileStorage storage;
  try {
    storage.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception&) {
  }
  if (!storage.isOpened()) {
    throw OrderError("stroke order model " + file.string() + ": cannot be read");
  }
  StrokeOrderModel result;
  try {
    const int folds = static_cast<int>(storage["folds"]);
    const int features = static_cast<int>(storage["features"]);
    if (features != kPairFeatureCount) {
      throw OrderError("stroke order model " + file.string() + ": made for " +
                       std::to_string(features) + " features, this build has " +
                       std::to_string(kPairFeatureCount));
    }
    for (int fold = 0; fold < folds; ++fold) {
      auto model = cv::ml::Boost::create();
      model->read(storage["fold_" + std::to_string(fold)]);
      if (!model->isTrained()) throw OrderError("fold " + std::to_string(fold) + " is empty");
      result.impl_->models.push_back(model);
    }
  } catch (const cv::Exception& error) {
    throw OrderError("stroke order model " + file.string() + ": " + error.what());
  }
  if (result.impl_->models.size() < 2) {
    throw OrderError("stroke order model " + file.string() + ": fewer than 2 folds");
  }
  return result;
}

void StrokeOrderModel::save(const std::filesystem::path& file) const {
  cv::FileStorage storage(file.string(), cv::FileStorage::WRITE);
  if (!storage.isOpened()) throw OrderError("cannot write " + file.string());
  storage << "folds" << folds() << "features" << kPairFeatureCount;
  for (int fold = 0; fold < folds(); ++fold) {
    storage << "fold_" + std::to_string(fold) << "{";
    impl_->models[fold]->write(storage);
    storage << "}";
  }
}

int StrokeOrderModel::folds() const { return static_cast<int>(impl_->models.size()); }

std::vector<std::vector<double>> StrokeOrderModel::precedence(
    const std::vector<StrokeShape>& strokes, int fold) const {
  if (fold >= folds()) {
    throw OrderError("stroke order: fold " + std::to_string(fold) + " of a " +
                     std::to_string(folds()) + "-fold model");
  }
  const size_t n = strokes.size();
  std::vector<std::vector<double>> precedes(n, std::vector<double>(n, 0.5));
  if (n < 2) return precedes;
  const auto features = pairFeatures(strokes);
  cv::Mat samples;
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a != b) samples.push_back(cv::Mat(features[a][b], true).reshape(1, 1));
    }
  }
  cv::Mat votes = cv::Mat::zeros(samples.rows, 1, CV_32F);
  int used = 0;
  for (int k = 0; k < folds(); ++k) {
    if (fold >= 0 && k != fold) continue;
    cv::Mat raw;
    // RAW_OUTPUT alone gives the class index (0 or 1); with PREDICT_SUM, the trees' sum.
    impl_->models[k]->predict(samples, raw,
                              static_cast<int>(cv::ml::StatModel::RAW_OUTPUT) |
                                  static_cast<int>(cv::ml::DTrees::PREDICT_SUM));
    votes += raw;
    ++used;
  }
  // Real AdaBoost's sum estimates half the log-odds. Both readings of a pair were scored:
  // their log-odds are averaged (a - b), which keeps the two apart even where each alone
  // would round to certainty.
  std::vector<std::vector<float>> half_log_odds(n, std::vector<float>(n, 0));
  int row = 0;
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a != b) half_log_odds[a][b] = votes.at<float>(row++) / static_cast<float>(used);
    }
  }
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a == b) continue;
      const double log_odds = static_cast<double>(half_log_odds[a][b]) - half_log_odds[b][a];
      precedes[a][b] = 1 / (1 + std::exp(-log_odds));
    }
  }
  return precedes;
}

std::vector<int> StrokeOrderModel::order(const std::vector<StrokeShape>& strokes, int fold) const {
  return rankByPrecedence(precedence(strokes, fold));
}

std::vector<int> rankByPrecedence(const std::vector<std::vector<double>>& precedes) {
  const int n = static_cast<int>(precedes.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> wins(n, 0);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a != b) wins[a] += precedes[a][b];
    }
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return wins[a] > wins[b]; });
  std::vector<std::vector<double>> log_precedes(n, std::vector<double>(n, 0));
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) log_precedes[a][b] = std::log(std::max(1e-9, precedes[a][b]));
  }
  auto agreement = [&](const std::vector<int>& candidate) {
    double total = 0;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) total += log_precedes[candidate[i]][candidate[j]];
    }
    return total;
  };
  double best = agreement(order);
  for (bool improved = true; improved;) {
    improved = false;
    for (int from = 0; from < n; ++from) {
      for (int to = 0; to < n; ++to) {
        if (to == from) continue;
        std::vector<int> candidate = order;
        const int stroke = candidate[from];
        candidate.erase(candidate.begin() + from);
        candidate.insert(candidate.begin() + to, stroke);
        const double score = agreement(candidate);
        if (score > best + 1e-12) {
          best = score;
          order = std::move(candidate);
          improved = true;
        }
      }
    }
  }
  return order;
}

std::vector<StrokeShape> shapesOf(const decompose::DecompositionResult& result) {
  std::vector<StrokeShape> shapes;
  for (const auto& stroke : result.strokes) {
    shapes.push_back({stroke.mask_working, stroke.skeleton_working});
  }
  return shapes;
}

void orderStrokes(decompose::DecompositionResult& result, const StrokeOrderModel* model, int fold) {
  if (result.strokes.size() < 2) return;
  const std::vector<StrokeShape> shapes = shapesOf(result);
  const std::vector<int> order = model ? model->order(shapes, fold) : readingOrder(shapes);
  std::vector<decompose::Stroke> sorted;
  sorted.reserve(order.size());
  for (int index : order) sorted.push_back(std::move(result.strokes[index]));
  result.strokes = std::move(sorted);
}

std::filesystem::path defaultModelPath() {
  if (const char* path = std::getenv("SHUFA_ORDER_MODEL"); path && *path) return path;
  return SHUFA_DEFAULT_ORDER_MODEL;
}

}  // namespace shufa::order
