// The libsvm C-SVC behind StrokeClassifier, its model file, and the grid search.
#include <libsvm/svm.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "learn/classify.hpp"
#include "order/order.hpp"

namespace shufa::learn {
namespace {

constexpr const char* kMagic = "shufa-stroke-classifier 1";

void silent(const char*) {}

// libsvm reports progress through one process-wide print function: silence it once.
void silenceLibsvm() {
  static std::once_flag once;
  std::call_once(once, [] { svm_set_print_string_function(&silent); });
}

/// Features as libsvm's sparse rows (index 1.., terminated by index -1).
std::vector<svm_node> toNodes(const std::vector<double>& features) {
  std::vector<svm_node> nodes;
  nodes.reserve(features.size() + 1);
  for (size_t i = 0; i < features.size(); ++i) {
    nodes.push_back({static_cast<int>(i) + 1, features[i]});
  }
  nodes.push_back({-1, 0});
  return nodes;
}

/// A libsvm problem that owns its rows.
struct Problem {
  std::vector<std::vector<svm_node>> rows;
  std::vector<svm_node*> row_pointers;
  std::vector<double> labels;
  svm_problem problem{};

  Problem(const std::vector<const LabeledStroke*>& strokes,
          const std::map<std::string, int>& class_index) {
    for (const LabeledStroke* stroke : strokes) {
      rows.push_back(toNodes(stroke->features));
      labels.push_back(class_index.at(stroke->type));
    }
    for (auto& row : rows) row_pointers.push_back(row.data());
    problem.l = static_cast<int>(rows.size());
    problem.y = labels.data();
    problem.x = row_pointers.data();
  }
};

svm_parameter toLibsvm(const SvmParams& params) {
  svm_parameter p{};
  p.svm_type = C_SVC;
  p.kernel_type = RBF;
  p.gamma = params.gamma;
  p.C = params.c;
  p.cache_size = params.cache_mb;
  p.eps = params.tolerance;
  p.shrinking = 1;
  p.probability = params.probability ? 1 : 0;
  return p;
}

std::vector<std::string> classesOf(const std::vector<const LabeledStroke*>& strokes) {
  std::vector<std::string> classes;
  for (const auto* s : strokes) classes.push_back(s->type);
  std::sort(classes.begin(), classes.end());
  classes.erase(std::unique(classes.begin(), classes.end()), classes.end());
  return classes;
}

std::string temporaryPath() {
  static std::atomic<unsigned> counter{0};
  std::random_device seed;
  return (std::filesystem::temp_directory_path() /
          ("shufa-svm-" + std::to_string(seed()) + "-" + std::to_string(counter++) + ".model"))
      .string();
}

}  // namespace

struct StrokeClassifier::Model {
  svm_model* svm = nullptr;
  // A trained model points into its problem's rows; a loaded one owns its vectors.
  std::unique_ptr<Problem> problem;
  ~Model() {
    if (svm) svm_free_and_destroy_model(&svm);
  }
};

StrokeClassifier::StrokeClassifier(std::unique_ptr<Model> model, std::vector<std::string> classes,
                                   LabelSet set)
    : model_(std::move(model)), classes_(std::move(classes)), set_(set) {}
StrokeClassifier::StrokeClassifier(StrokeClassifier&&) noexcept = default;
StrokeClassifier& StrokeClassifier::operator=(StrokeClassifier&&) noexcept = default;
StrokeClassifier::~StrokeClassifier() = default;

StrokeClassifier StrokeClassifier::train(const std::vector<LabeledStroke>& strokes,
                                         const SvmParams& params, LabelSet set) {
  silenceLibsvm();
  std::vector<const LabeledStroke*> usable;
  size_t width = 0;
  for (const auto& s : strokes) {
    if (s.type.empty()) throw ClassifyError("a training stroke has no type");
    if (width == 0) width = s.features.size();
    if (s.features.size() != width || width == 0) {
      throw ClassifyError("training strokes have " + std::to_string(s.features.size()) +
                          " features where " + std::to_string(width) + " were expected");
    }
    usable.push_back(&s);
  }
  const std::vector<std::string> classes = classesOf(usable);
  if (classes.size() < 2) {
    throw ClassifyError("training needs strokes of at least two types, got " +
                        std::to_string(classes.size()));
  }
  std::map<std::string, int> index;
  for (size_t i = 0; i < classes.size(); ++i) index[classes[i]] = static_cast<int>(i);
  auto model = std::make_unique<Model>();
  model->problem = std::make_unique<Problem>(usable, index);
  const svm_parameter p = toLibsvm(params);
  if (const char* error = svm_check_parameter(&model->problem->problem, &p)) {
    throw ClassifyError(std::string("libsvm refused the parameters: ") + error);
  }
  model->svm = svm_train(&model->problem->problem, &p);
  return StrokeClassifier(std::move(model), classes, set);
}

void StrokeClassifier::save(const std::string& path) const {
  const std::string svm_path = temporaryPath();
  if (svm_save_model(svm_path.c_str(), model_->svm) != 0) {
    throw ClassifyError("could not write the model to " + svm_path);
  }
  std::ifstream svm_file(svm_path);
  std::stringstream svm_text;
  svm_text << svm_file.rdbuf();
  svm_file.close();
  std::filesystem::remove(svm_path);

  std::ofstream out(path);
  out << kMagic << "\n"
      << "label_set " << labelSetName(set_) << "\n"
      << "features " << features_.points << " " << features_.scale_px << "\n"
      << "classes " << classes_.size() << "\n";
  for (const auto& c : classes_) out << c << "\n";
  out << "libsvm\n" << svm_text.str();
  if (!out) throw ClassifyError("could not write the model to " + path);
}

StrokeClassifier StrokeClassifier::load(const std::string& path) {
  silenceLibsvm();
  std::ifstream in(path);
  if (!in) throw ClassifyError(path + ": cannot open the model file");
  auto fail = [&](const std::string& why) { return ClassifyError(path + ": " + why); };
  std::string line;
  if (!std::getline(in, line) || line != kMagic) throw fail("not a shufa stroke classifier");
  std::string key, set_name;
  if (!(in >> key >> set_name) || key != "label_set") throw fail("no label_set line");
  FeatureParams features;
  if (!(in >> key >> features.points >> features.scale_px) || key != "features") {
    throw fail("no features line");
  }
  size_t count = 0;
  if (!(in >> key >> count) || key != "classes" || count < 2 || count > 10000) {
    throw fail("no classes line");
  }
  std::getline(in, line);
  std::vector<std::string> classes(count);
  for (auto& c : classes) {
    if (!std::getline(in, c) || c.empty()) throw fail("class names cut short");
  }
  if (!std::getline(in, line) || line != "libsvm") throw fail("no libsvm section");
  std::stringstream rest;
  rest << in.rdbuf();
  const std::string svm_path = temporaryPath();
  std::ofstream(svm_path) << rest.str();
  auto model = std::make_unique<Model>();
  model->svm = svm_load_model(svm_path.c_str());
  std::filesystem::remove(svm_path);
  if (!model->svm) throw fail("the libsvm section does not load");
  if (model->svm->nr_class != static_cast<int>(count)) {
    throw fail("the libsvm section has " + std::to_string(model->svm->nr_class) +
               " classes, the header " + std::to_string(count));
  }
  StrokeClassifier classifier(std::move(model), classes, parseLabelSet(set_name));
  classifier.features_ = features;
  return classifier;
}

Prediction StrokeClassifier::predict(const std::vector<double>& features) const {
  const std::vector<svm_node> nodes = toNodes(features);
  const int n = model_->svm->nr_class;
  std::vector<int> labels(n);
  svm_get_labels(model_->svm, labels.data());
  Prediction prediction;
  if (svm_check_probability_model(model_->svm)) {
    std::vector<double> probability(n);
    const double label = svm_predict_probability(model_->svm, nodes.data(), probability.data());
    for (int i = 0; i < n; ++i)
      prediction.probabilities.emplace_back(classes_[labels[i]], probability[i]);
    std::sort(prediction.probabilities.begin(), prediction.probabilities.end(),
              [](const auto& a, const auto& b) { return a.second > b.second; });
    prediction.type = classes_[static_cast<int>(label)];
    for (const auto& [type, p] : prediction.probabilities) {
      if (type == prediction.type) prediction.confidence = p;
    }
  } else {
    prediction.type = classes_[static_cast<int>(svm_predict(model_->svm, nodes.data()))];
    prediction.confidence = 1;
    prediction.probabilities = {{prediction.type, 1.0}};
  }
  return prediction;
}

int StrokeClassifier::supportVectors() const { return model_->svm->l; }

void ConfusionMatrix::add(const std::string& truth, const std::string& predicted) {
  auto indexOf = [&](const std::string& name) {
    auto it = std::find(classes.begin(), classes.end(), name);
    if (it != classes.end()) return static_cast<size_t>(it - classes.begin());
    classes.push_back(name);
    for (auto& row : counts) row.push_back(0);
    counts.emplace_back(classes.size(), 0);
    return classes.size() - 1;
  };
  const size_t t = indexOf(truth);
  const size_t p = indexOf(predicted);
  ++counts[t][p];
}

long ConfusionMatrix::total() const {
  long sum = 0;
  for (const auto& row : counts)
    for (long c : row) sum += c;
  return sum;
}

double ConfusionMatrix::accuracy() const {
  long right = 0;
  for (size_t i = 0; i < counts.size(); ++i) right += counts[i][i];
  const long all = total();
  return all == 0 ? 0 : static_cast<double>(right) / all;
}

std::optional<double> ConfusionMatrix::recall(const std::string& type) const {
  auto it = std::find(classes.begin(), classes.end(), type);
  if (it == classes.end()) return std::nullopt;
  const auto& row = counts[it - classes.begin()];
  long all = 0;
  for (long c : row) all += c;
  if (all == 0) return std::nullopt;
  return static_cast<double>(row[it - classes.begin()]) / all;
}

ConfusionMatrix evaluate(const StrokeClassifier& classifier,
                         const std::vector<LabeledStroke>& strokes) {
  ConfusionMatrix matrix;
  matrix.classes = classifier.classes();
  matrix.counts.assign(matrix.classes.size(), std::vector<long>(matrix.classes.size(), 0));
  for (const auto& s : strokes) matrix.add(s.type, classifier.predict(s.features).type);
  return matrix;
}

GridSearchResult gridSearch(const std::vector<LabeledStroke>& strokes,
                            const GridSearchParams& params, SvmParams base) {
  if (params.folds < 2) throw ClassifyError("grid search needs at least 2 folds");
  base.probability = false;
  GridSearchResult result;
  for (double lc : params.log2_c)
    for (double lg : params.log2_gamma) result.grid.push_back({std::exp2(lc), std::exp2(lg), 0});

  // Each (point, fold) is one training; threads take them in turn.
  std::vector<std::vector<LabeledStroke>> train(params.folds), test(params.folds);
  for (const auto& s : strokes) {
    const int fold = order::foldOf(s.character, params.folds);
    for (int f = 0; f < params.folds; ++f) (f == fold ? test : train)[f].push_back(s);
  }
  std::vector<std::vector<long>> right(result.grid.size(), std::vector<long>(params.folds, 0));
  std::atomic<size_t> next{0};
  const size_t jobs = result.grid.size() * params.folds;
  std::mutex failure_lock;
  std::string failure;
  auto work = [&] {
    for (size_t job; (job = next++) < jobs;) {
      const size_t point = job / params.folds;
      const int fold = static_cast<int>(job % params.folds);
      if (test[fold].empty()) continue;
      SvmParams p = base;
      p.c = result.grid[point].c;
      p.gamma = result.grid[point].gamma;
      try {
        const StrokeClassifier model = StrokeClassifier::train(train[fold], p);
        right[point][fold] =
            static_cast<long>(evaluate(model, test[fold]).accuracy() * test[fold].size() + 0.5);
      } catch (const ClassifyError& error) {
        std::lock_guard<std::mutex> lock(failure_lock);
        failure = error.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, params.threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (!failure.empty()) throw ClassifyError("grid search: " + failure);

  for (size_t i = 0; i < result.grid.size(); ++i) {
    long sum = 0;
    for (long r : right[i]) sum += r;
    result.grid[i].accuracy = static_cast<double>(sum) / static_cast<double>(strokes.size());
    if (result.grid[i].accuracy > result.best.accuracy) result.best = result.grid[i];
  }
  return result;
}

}  // namespace shufa::learn
