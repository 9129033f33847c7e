// Boosted-tree pairwise order models (OpenCV ml) and the ranking they induce.
#include <opencv2/ml.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <set>

#include "order/order.hpp"

#include "core/binary_file.hpp"
#include "core/resources.hpp"
#include "math/parallel.hpp"
#include "order/boosted_trees.hpp"

namespace shufa::order {

struct StrokeOrderModel::Impl {
  std::vector<detail::BoostedTrees> trees;  // trees[k] never saw fold k
  // The same as cv::ml models, when trained or read from YAML: what save() writes as YAML
  // and what the plain trees are checked against.
  std::vector<cv::Ptr<cv::ml::Boost>> opencv;
  ExemplarIndex exemplars;

  void setOpenCv(std::vector<cv::Ptr<cv::ml::Boost>> models) {
    trees.clear();
    for (const auto& model : models)
      trees.push_back(detail::BoostedTrees::fromOpenCv(*model, kPairFeatureCount));
    opencv = std::move(models);
  }
};

StrokeOrderModel::StrokeOrderModel() : impl_(std::make_unique<Impl>()) {}
StrokeOrderModel::StrokeOrderModel(StrokeOrderModel&&) noexcept = default;
StrokeOrderModel& StrokeOrderModel::operator=(StrokeOrderModel&&) noexcept = default;
StrokeOrderModel::~StrokeOrderModel() = default;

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

/// Each character once (its first example), in the frame the recall compares.
std::vector<Exemplar> exemplarsOf(const std::vector<OrderExample>& examples, int folds) {
  std::vector<Exemplar> exemplars;
  std::set<std::string> seen;
  for (const auto& example : examples) {
    if (!seen.insert(example.character).second) continue;
    exemplars.push_back(
        exemplarOf(example.character, core::foldOf(example.character, folds), example.strokes));
  }
  return exemplars;
}

constexpr int kExemplarColumns = 13;
/// Files written before the ink pieces were stored lack the last column.
constexpr int kExemplarColumnsWithoutPieces = 12;
/// Unit-frame coordinates are stored in these steps: far finer than the match distance, and
/// integers keep the file small.
constexpr double kExemplarUnitSteps = 10000;

int quantized(float unit) { return static_cast<int>(std::lround(unit * kExemplarUnitSteps)); }
float unquantized(int steps) { return static_cast<float>(steps / kExemplarUnitSteps); }

/// Exemplars as a CV_32S table, a row per stroke in writing order: exemplar index, fold,
/// then start, end and centroid (x, y) and box (x, y, width, height) in kExemplarUnitSteps,
/// then the stroke's ink piece.
cv::Mat exemplarTable(const std::vector<Exemplar>& exemplars) {
  cv::Mat table(0, kExemplarColumns, CV_32S);
  for (size_t i = 0; i < exemplars.size(); ++i) {
    for (const auto& stroke : exemplars[i].strokes) {
      cv::Mat row = (cv::Mat_<int>(1, kExemplarColumns) << static_cast<int>(i), exemplars[i].fold,
                     quantized(stroke.start.x), quantized(stroke.start.y), quantized(stroke.end.x),
                     quantized(stroke.end.y), quantized(stroke.centroid.x),
                     quantized(stroke.centroid.y), quantized(stroke.box.x), quantized(stroke.box.y),
                     quantized(stroke.box.width), quantized(stroke.box.height), stroke.ink_piece);
      table.push_back(row);
    }
  }
  return table;
}

std::vector<Exemplar> exemplarsFromTable(const cv::Mat& table, int folds) {
  std::vector<Exemplar> exemplars;
  if (table.empty()) return exemplars;
  if ((table.cols != kExemplarColumns && table.cols != kExemplarColumnsWithoutPieces) ||
      table.type() != CV_32S) {
    throw OrderError("exemplars: not a table of " + std::to_string(kExemplarColumns) +
                     " integer columns");
  }
  for (int r = 0; r < table.rows; ++r) {
    const int* row = table.ptr<int>(r);
    const int index = row[0], fold = row[1];
    if (index == static_cast<int>(exemplars.size())) {
      exemplars.emplace_back();
      exemplars.back().fold = fold;
    } else if (index != static_cast<int>(exemplars.size()) - 1) {
      throw OrderError("exemplars: row " + std::to_string(r) + " out of order");
    }
    if (fold < 0 || fold >= folds || fold != exemplars.back().fold) {
      throw OrderError("exemplars: row " + std::to_string(r) + " has fold " + std::to_string(fold));
    }
    auto point = [&](int column) {
      return cv::Point2f(unquantized(row[column]), unquantized(row[column + 1]));
    };
    const int ink_piece = table.cols == kExemplarColumns ? row[12] : -1;
    exemplars.back().strokes.push_back(
        {point(2), point(4), point(6), cv::Rect2f(point(8), cv::Size2f(point(10))), ink_piece});
  }
  return exemplars;
}

}  // namespace

StrokeOrderModel StrokeOrderModel::train(const std::vector<OrderExample>& examples,
                                         const OrderTrainParams& params) {
  if (params.folds < 2) throw OrderError("stroke order training: need at least 2 folds");
  if (params.trees < 1 || params.tree_depth < 1) {
    throw OrderError("stroke order training: trees and tree_depth must be positive");
  }
  StrokeOrderModel result;
  std::vector<cv::Ptr<cv::ml::Boost>> models(params.folds);
  math::parallelFor(static_cast<size_t>(params.folds), params.threads, [&](size_t fold) {
    std::vector<const OrderExample*> training;
    for (const auto& example : examples) {
      if (core::foldOf(example.character, params.folds) != static_cast<int>(fold)) {
        training.push_back(&example);
      }
    }
    models[fold] = trainOne(training, params);
  });
  result.impl_->setOpenCv(std::move(models));
  result.impl_->exemplars = ExemplarIndex(exemplarsOf(examples, params.folds));
  return result;
}

namespace {

constexpr const char* kBinaryMagic = "shufa-stroke-order";
constexpr uint32_t kBinaryVersion = 1;

bool isBinaryPath(const std::filesystem::path& file) { return file.extension() == ".bin"; }

}  // namespace

StrokeOrderModel StrokeOrderModel::load(const std::filesystem::path& file) {
  // Checked here because OpenCV would also log its own complaint to stderr.
  if (!std::ifstream(file).good()) {
    throw OrderError("stroke order model " + file.string() + ": cannot be read");
  }
  StrokeOrderModel result = core::hasMagic(file, kBinaryMagic) ? loadBinary(file) : loadYaml(file);
  if (result.impl_->trees.size() < 2) {
    throw OrderError("stroke order model " + file.string() + ": fewer than 2 folds");
  }
  return result;
}

StrokeOrderModel StrokeOrderModel::loadYaml(const std::filesystem::path& file) {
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
    std::vector<cv::Ptr<cv::ml::Boost>> models;
    for (int fold = 0; fold < folds; ++fold) {
      auto model = cv::ml::Boost::create();
      model->read(storage["fold_" + std::to_string(fold)]);
      if (!model->isTrained()) throw OrderError("fold " + std::to_string(fold) + " is empty");
      models.push_back(model);
    }
    result.impl_->setOpenCv(std::move(models));
    // Models made before recall have no exemplars: they order by their trees alone.
    cv::Mat table;
    if (!storage["exemplars"].empty()) storage["exemplars"] >> table;
    result.impl_->exemplars = ExemplarIndex(exemplarsFromTable(table, folds));
  } catch (const cv::Exception& error) {
    throw OrderError("stroke order model " + file.string() + ": " + error.what());
  } catch (const std::invalid_argument& error) {
    throw OrderError("stroke order model " + file.string() + ": " + error.what());
  }
  return result;
}

StrokeOrderModel StrokeOrderModel::loadBinary(const std::filesystem::path& file) {
  StrokeOrderModel result;
  try {
    core::BinaryReader in(file, kBinaryMagic);
    if (const auto version = in.value<uint32_t>(); version != kBinaryVersion) {
      throw OrderError("stroke order model " + file.string() + ": version " +
                       std::to_string(version) + ", this build reads " +
                       std::to_string(kBinaryVersion));
    }
    const auto features = in.value<int32_t>();
    if (features != kPairFeatureCount) {
      throw OrderError("stroke order model " + file.string() + ": made for " +
                       std::to_string(features) + " features, this build has " +
                       std::to_string(kPairFeatureCount));
    }
    const auto folds = in.value<int32_t>();
    if (folds < 2 || folds > 64) throw core::BinaryFormatError(std::to_string(folds) + " folds");
    for (int fold = 0; fold < folds; ++fold)
      result.impl_->trees.push_back(detail::BoostedTrees::read(in, kPairFeatureCount));
    const auto cells = in.array<int32_t>(uint64_t{1} << 28);
    if (cells.size() % kExemplarColumns != 0) {
      throw core::BinaryFormatError("an exemplar table of " + std::to_string(cells.size()) +
                                    " cells");
    }
    in.expectEnd();
    const cv::Mat table(static_cast<int>(cells.size() / kExemplarColumns), kExemplarColumns, CV_32S,
                        const_cast<int32_t*>(cells.data()));
    result.impl_->exemplars = ExemplarIndex(exemplarsFromTable(table, folds));
  } catch (const core::BinaryFormatError& error) {
    throw OrderError("stroke order model " + file.string() + ": " + error.what());
  }
  return result;
}

void StrokeOrderModel::save(const std::filesystem::path& file) const {
  if (isBinaryPath(file)) {
    core::BinaryWriter out(kBinaryMagic);
    out.value(kBinaryVersion);
    out.value<int32_t>(kPairFeatureCount);
    out.value<int32_t>(folds());
    for (const auto& trees : impl_->trees) trees.write(out);
    const cv::Mat table = exemplarTable(impl_->exemplars.exemplars());
    std::vector<int32_t> cells;
    if (!table.empty()) cells.assign(table.ptr<int32_t>(), table.ptr<int32_t>() + table.total());
    out.array(cells);
    try {
      out.save(file);
    } catch (const core::BinaryFormatError& error) {
      throw OrderError(error.what());
    }
    return;
  }
  if (impl_->opencv.empty()) {
    throw OrderError("cannot write " + file.string() +
                     ": a model read from a binary file is written only as .bin");
  }
  cv::FileStorage storage(file.string(), cv::FileStorage::WRITE);
  if (!storage.isOpened()) throw OrderError("cannot write " + file.string());
  storage << "folds" << folds() << "features" << kPairFeatureCount;
  storage << "exemplars" << exemplarTable(impl_->exemplars.exemplars());
  for (int fold = 0; fold < folds(); ++fold) {
    storage << "fold_" + std::to_string(fold) << "{";
    impl_->opencv[fold]->write(storage);
    storage << "}";
  }
}

int StrokeOrderModel::folds() const { return static_cast<int>(impl_->trees.size()); }

const std::vector<Exemplar>& StrokeOrderModel::exemplars() const {
  return impl_->exemplars.exemplars();
}

void StrokeOrderModel::setExemplars(std::vector<Exemplar> exemplars) {
  ExemplarIndex index(std::move(exemplars));
  if (index.foldsNeeded() > folds()) {
    throw OrderError("stroke order: exemplars of " + std::to_string(index.foldsNeeded()) +
                     " folds for a " + std::to_string(folds()) + "-fold model");
  }
  impl_->exemplars = std::move(index);
}

std::vector<std::vector<double>> StrokeOrderModel::precedence(
    const std::vector<StrokeShape>& strokes, int fold) const {
  return precedenceBy(strokes, fold, false);
}

std::vector<std::vector<double>> StrokeOrderModel::precedenceByOpenCv(
    const std::vector<StrokeShape>& strokes, int fold) const {
  if (impl_->opencv.empty()) {
    throw OrderError("stroke order: a model read from a binary file has no cv::ml form");
  }
  return precedenceBy(strokes, fold, true);
}

std::vector<std::vector<double>> StrokeOrderModel::precedenceBy(
    const std::vector<StrokeShape>& strokes, int fold, bool by_opencv) const {
  if (fold >= folds()) {
    throw OrderError("stroke order: fold " + std::to_string(fold) + " of a " +
                     std::to_string(folds()) + "-fold model");
  }
  const size_t n = strokes.size();
  std::vector<std::vector<double>> precedes(n, std::vector<double>(n, 0.5));
  if (n < 2) return precedes;
  const ModelInput input = modelInput(strokes);
  const auto& features = input.features;
  std::vector<const std::vector<float>*> samples;
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a != b) samples.push_back(&features[a][b]);
    }
  }
  std::vector<float> votes(samples.size(), 0.f);
  int used = 0;
  for (int k = 0; k < folds(); ++k) {
    if (fold >= 0 && k != fold) continue;
    if (by_opencv) {
      cv::Mat rows;
      for (const auto* sample : samples) rows.push_back(cv::Mat(*sample, true).reshape(1, 1));
      cv::Mat raw;
      // RAW_OUTPUT alone gives the class index (0 or 1); with PREDICT_SUM, the trees' sum.
      impl_->opencv[k]->predict(rows, raw,
                                static_cast<int>(cv::ml::StatModel::RAW_OUTPUT) |
                                    static_cast<int>(cv::ml::DTrees::PREDICT_SUM));
      for (size_t r = 0; r < samples.size(); ++r) votes[r] += raw.at<float>(static_cast<int>(r));
    } else {
      for (size_t r = 0; r < samples.size(); ++r)
        votes[r] += impl_->trees[k].sum(samples[r]->data());
    }
    ++used;
  }
  // Real AdaBoost's sum estimates half the log-odds. Both readings of a pair were scored:
  // their log-odds are averaged (a - b), which keeps the two apart even where each alone
  // would round to certainty. The recall of known characters is added after the trees, not
  // given to them as a feature: trees trained with it learnt to lean on it too little
  // (their training pairs were already fit by shape), 76.8% held out against 79.5% this way.
  const std::vector<std::vector<double>> evidence =
      impl_->exemplars.exemplars().empty()
          ? std::vector<std::vector<double>>(n, std::vector<double>(n, 0))
          : recallEvidence(recallPairs(input.exemplar, impl_->exemplars, folds()), fold);
  std::vector<std::vector<float>> half_log_odds(n, std::vector<float>(n, 0));
  int row = 0;
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a != b) half_log_odds[a][b] = votes[row++] / static_cast<float>(used);
    }
  }
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = 0; b < n; ++b) {
      if (a == b) continue;
      const double log_odds = static_cast<double>(half_log_odds[a][b]) - half_log_odds[b][a] +
                              kRecallLogOdds * evidence[a][b];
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
  std::vector<StrokeShape> shapes = shapesOf(result);
  // The order rules hold on the page's axes: a turned photo is turned back first.
  if (std::abs(result.page_skew_rad) >= kMinDeskewRad) {
    shapes = turnedShapes(shapes, -result.page_skew_rad);
  }
  const std::vector<int> order = model ? model->order(shapes, fold) : readingOrder(shapes);
  std::vector<decompose::Stroke> sorted;
  sorted.reserve(order.size());
  for (int index : order) sorted.push_back(std::move(result.strokes[index]));
  result.strokes = std::move(sorted);
}

std::filesystem::path defaultModelPath() {
  const auto binary = core::resourcePath("SHUFA_ORDER_MODEL", "data/stroke-order.bin");
  if (std::filesystem::exists(binary)) return binary;
  return core::resourcePath("SHUFA_ORDER_MODEL", "assets/models/stroke-order.yml.gz");
}

}  // namespace shufa::order
