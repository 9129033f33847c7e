// The libsvm C-SVC behind StrokeClassifier, its model file, and the grid search.
#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <locale>
#include <map>
#include <mutex>
#include <sstream>

#include "core/binary_file.hpp"
#include "core/vocabulary.hpp"
#include "learn/classify.hpp"
#include "learn/rbf_predictor.hpp"
#include "math/parallel.hpp"

namespace shufa::learn {
namespace {

constexpr const char* kMagic = "shufa-stroke-classifier 1";
constexpr const char* kBinaryMagic = "shufa-stroke-classifier";
constexpr uint32_t kBinaryVersion = 1;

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

}  // namespace

struct StrokeClassifier::Model {
  svm_model* svm = nullptr;
  // A trained model points into its problem's rows; a loaded one owns its vectors.
  std::unique_ptr<Problem> problem;
  std::optional<detail::RbfPredictor> fast;  ///< Set when the model is ready.
  ~Model() {
    if (svm) svm_free_and_destroy_model(&svm);
  }
};

StrokeClassifier::StrokeClassifier(std::unique_ptr<Model> model, std::vector<std::string> classes,
                                   LabelSet set, const FeatureParams& features)
    : model_(std::move(model)), classes_(std::move(classes)), set_(set), features_(features) {
  model_->fast.emplace(*model_->svm, 2 * (features_.points - 1));
}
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
  if (params.probability) {
    // Probability estimates split their cross-validation with the C library's rand(): one
    // training at a time, from the same seed, so that a model is the same on every run.
    static std::mutex rand_lock;
    std::lock_guard<std::mutex> lock(rand_lock);
    std::srand(1);
    model->svm = svm_train(&model->problem->problem, &p);
  } else {
    model->svm = svm_train(&model->problem->problem, &p);
  }
  return StrokeClassifier(std::move(model), classes, set, FeatureParams{});
}

// The model's own text, written and read here rather than by svm_save_model and
// svm_load_model: those switch the whole process's locale while they run (not thread-safe)
// and trust their input (a cut file overruns their buffers).
void StrokeClassifier::save(const std::string& path) const {
  if (std::filesystem::path(path).extension() == ".bin") return saveBinary(path);
  const svm_model& m = *model_->svm;
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(17);
  out << kMagic << "\n"
      << "label_set " << labelSetName(set_) << "\n"
      << "features " << features_.points << " " << features_.scale_px << "\n"
      << "classes " << classes_.size() << "\n";
  for (const auto& c : classes_) out << c << "\n";
  const int n = m.nr_class, pairs = n * (n - 1) / 2;
  out << "svm " << n << " " << m.l << " " << m.param.gamma << " " << (m.probA ? 1 : 0) << "\n";
  auto list = [&](const char* name, auto* values, int count) {
    out << name;
    for (int i = 0; i < count; ++i) out << " " << values[i];
    out << "\n";
  };
  list("labels", m.label, n);
  list("nsv", m.nSV, n);
  list("rho", m.rho, pairs);
  if (m.probA) {
    list("prob_a", m.probA, pairs);
    list("prob_b", m.probB, pairs);
  }
  for (int i = 0; i < m.l; ++i) {
    for (int k = 0; k < n - 1; ++k) out << m.sv_coef[k][i] << " ";
    for (const svm_node* node = m.SV[i]; node->index != -1; ++node) {
      out << node->index << ":" << node->value << " ";
    }
    out << "\n";
  }
  std::ofstream file(path);
  file << out.str();
  if (!file) throw ClassifyError(path + ": could not write the model file");
}

namespace {

/// An svm_model laid out as svm_load_model lays one out, so that svm_free_and_destroy_model
/// frees it: every array malloc'ed, all support vectors in one block.
template <typename T>
T* allocated(size_t count) {
  T* p = static_cast<T*>(std::calloc(std::max<size_t>(1, count), sizeof(T)));
  if (!p) throw std::bad_alloc();
  return p;
}

struct ModelReader {
  std::string text;  ///< The whole file; `in` reads a copy of it.
  std::istringstream in;
  std::string path;
  ClassifyError fail(const std::string& why) const { return ClassifyError(path + ": " + why); }
  template <typename T>
  void values(const char* name, T* into, int count) {
    std::string key;
    if (!(in >> key) || key != name) throw fail(std::string("no ") + name + " line");
    for (int i = 0; i < count; ++i) {
      if (!(in >> into[i])) throw fail(std::string(name) + " line cut short");
    }
  }
};

/// Frees a model made by allocateModel (svm_free_and_destroy_model) unless emptied.
struct ModelGuard {
  svm_model* model;
  void (*destroy)(svm_model**);
  ModelGuard(svm_model* m, void (*f)(svm_model**)) : model(m), destroy(f) {}
  ModelGuard(const ModelGuard&) = delete;
  ModelGuard& operator=(const ModelGuard&) = delete;
  ~ModelGuard() {
    if (model) destroy(&model);
  }
  svm_model*& operator*() { return model; }
};

/// An RBF C-SVC model of n classes and `total` support vectors of `dims` features, every
/// array allocated (zeroed) and each support vector's row, terminator included, in one block.
svm_model* allocateModel(int n, int total, int dims, double gamma, bool probability) {
  const int pairs = n * (n - 1) / 2;
  svm_model* m = allocated<svm_model>(1);
  ModelGuard guard(m, svm_free_and_destroy_model);
  m->param.svm_type = C_SVC;
  m->param.kernel_type = RBF;
  m->param.gamma = gamma;
  m->nr_class = n;
  m->l = total;
  m->free_sv = 1;
  m->label = allocated<int>(n);
  m->nSV = allocated<int>(n);
  m->rho = allocated<double>(pairs);
  if (probability) {
    m->probA = allocated<double>(pairs);
    m->probB = allocated<double>(pairs);
  }
  m->sv_coef = allocated<double*>(n - 1);
  for (int k = 0; k < n - 1; ++k) m->sv_coef[k] = allocated<double>(total);
  m->SV = allocated<svm_node*>(total);
  svm_node* block = allocated<svm_node>(static_cast<size_t>(total) * (dims + 1));
  for (int i = 0; i < total; ++i) {
    m->SV[i] = block + static_cast<size_t>(i) * (dims + 1);
    m->SV[i][dims] = {-1, 0};
  }
  *guard = nullptr;
  return m;
}

/// Why labels and per-class counts are unusable (labels not 0..n-1 once each, a negative
/// count, counts not adding up to total), or null.
const char* badClassCounts(const int* labels, const int* counts, int n, int total) {
  std::vector<bool> seen(n, false);
  long sum = 0;
  for (int i = 0; i < n; ++i) {
    if (labels[i] < 0 || labels[i] >= n || seen[labels[i]]) return "labels are not 0..n-1";
    seen[labels[i]] = true;
    if (counts[i] < 0) return "negative support vector count";
    sum += counts[i];
  }
  return sum == total ? nullptr : "support vector counts do not add up";
}

svm_model* readSvm(ModelReader& r, int classes, int dims) {
  std::string key;
  int n = 0, total = 0, probability = 0;
  double gamma = 0;
  if (!(r.in >> key >> n >> total >> gamma >> probability) || key != "svm") {
    throw r.fail("no svm line");
  }
  if (n != classes)
    throw r.fail("svm section has " + std::to_string(n) + " classes, the header " +
                 std::to_string(classes));
  if (total < 1 || !(gamma > 0) || !std::isfinite(gamma)) throw r.fail("bad svm line");
  // What follows is the end of this line, the labels, nsv and rho lines (and the two
  // probability lines), then one whole line per support vector: fewer is a cut file.
  const size_t at = std::min<size_t>(r.text.size(), static_cast<size_t>(r.in.tellg()));
  if (std::count(r.text.begin() + at, r.text.end(), '\n') < total + 4 + 2L * (probability != 0)) {
    throw r.fail("support vectors cut short");
  }
  const int pairs = n * (n - 1) / 2;
  ModelGuard guard(allocateModel(n, total, dims, gamma, probability != 0),
                   svm_free_and_destroy_model);
  svm_model* m = *guard;
  r.values("labels", m->label, n);
  r.values("nsv", m->nSV, n);
  r.values("rho", m->rho, pairs);
  if (const char* why = badClassCounts(m->label, m->nSV, n, total)) throw r.fail(why);
  if (probability) {
    r.values("prob_a", m->probA, pairs);
    r.values("prob_b", m->probB, pairs);
  }
  std::string line;
  std::getline(r.in, line);
  for (int i = 0; i < total; ++i) {
    if (!std::getline(r.in, line)) throw r.fail("support vectors cut short");
    std::istringstream row(line);
    row.imbue(std::locale::classic());
    for (int k = 0; k < n - 1; ++k) {
      if (!(row >> m->sv_coef[k][i]))
        throw r.fail("support vector " + std::to_string(i) + " cut short");
    }
    int used = 0, index = 0, last = 0;
    char colon = 0;
    double value = 0;
    while (row >> index >> colon >> value) {
      if (colon != ':' || index <= last || index > dims || used >= dims || !std::isfinite(value)) {
        throw r.fail("support vector " + std::to_string(i) + " is malformed");
      }
      m->SV[i][used++] = {index, value};
      last = index;
    }
    if (!row.eof() || used != dims) {
      throw r.fail("support vector " + std::to_string(i) + " is malformed");
    }
    m->SV[i][used] = {-1, 0};
  }
  *guard = nullptr;
  return m;
}

}  // namespace

StrokeClassifier StrokeClassifier::load(const std::string& path) {
  silenceLibsvm();
  if (core::hasMagic(path, kBinaryMagic)) return loadBinary(path);
  std::ifstream file(path);
  if (!file) throw ClassifyError(path + ": cannot open the model file");
  std::string text{std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
  ModelReader r{text, std::istringstream(text), path};
  r.in.imbue(std::locale::classic());
  std::string line;
  if (!std::getline(r.in, line) || line != kMagic) throw r.fail("not a shufa stroke classifier");
  std::string key, set_name;
  if (!(r.in >> key >> set_name) || key != "label_set") throw r.fail("no label_set line");
  if (set_name != "five" && set_name != "full")
    throw r.fail("unknown label set '" + set_name + "'");
  FeatureParams features;
  if (!(r.in >> key >> features.points >> features.scale_px) || key != "features" ||
      features.points < 2 || features.points > 1000 || !(features.scale_px > 0) ||
      !std::isfinite(features.scale_px)) {
    throw r.fail("no valid features line");
  }
  size_t count = 0;
  if (!(r.in >> key >> count) || key != "classes" || count < 2 || count > 10000) {
    throw r.fail("no classes line");
  }
  std::getline(r.in, line);
  std::vector<std::string> classes(count);
  for (auto& c : classes) {
    if (!std::getline(r.in, c) || c.empty()) throw r.fail("class names cut short");
  }
  auto model = std::make_unique<Model>();
  model->svm = readSvm(r, static_cast<int>(count), 2 * (features.points - 1));
  return StrokeClassifier(std::move(model), classes, parseLabelSet(set_name), features);
}

void StrokeClassifier::saveBinary(const std::string& path) const {
  const svm_model& m = *model_->svm;
  const int n = m.nr_class, pairs = n * (n - 1) / 2, dims = 2 * (features_.points - 1);
  core::BinaryWriter out(kBinaryMagic);
  out.value(kBinaryVersion);
  out.text(labelSetName(set_));
  out.value<int32_t>(features_.points);
  out.value<double>(features_.scale_px);
  out.value<uint64_t>(classes_.size());
  for (const auto& c : classes_) out.text(c);
  out.value<int32_t>(n);
  out.value<int32_t>(m.l);
  out.value<double>(m.param.gamma);
  out.array(std::vector<int32_t>(m.label, m.label + n));
  out.array(std::vector<int32_t>(m.nSV, m.nSV + n));
  out.array(std::vector<double>(m.rho, m.rho + pairs));
  out.array(m.probA ? std::vector<double>(m.probA, m.probA + pairs) : std::vector<double>());
  out.array(m.probB ? std::vector<double>(m.probB, m.probB + pairs) : std::vector<double>());
  std::vector<double> coefficients, vectors;
  for (int k = 0; k < n - 1; ++k)
    coefficients.insert(coefficients.end(), m.sv_coef[k], m.sv_coef[k] + m.l);
  for (int i = 0; i < m.l; ++i) {
    int used = 0;
    for (const svm_node* node = m.SV[i]; node->index != -1; ++node, ++used) {
      if (node->index != used + 1) throw ClassifyError(path + ": a sparse support vector");
      vectors.push_back(node->value);
    }
    if (used != dims) throw ClassifyError(path + ": a support vector of another length");
  }
  out.array(coefficients);
  out.array(vectors);
  try {
    out.save(path);
  } catch (const core::BinaryFormatError& error) {
    throw ClassifyError(error.what());
  }
}

StrokeClassifier StrokeClassifier::loadBinary(const std::string& path) {
  try {
    core::BinaryReader in(path, kBinaryMagic);
    if (const auto version = in.value<uint32_t>(); version != kBinaryVersion) {
      throw ClassifyError(path + ": version " + std::to_string(version) + ", this build reads " +
                          std::to_string(kBinaryVersion));
    }
    const std::string set_name = in.text(16);
    if (set_name != "five" && set_name != "full")
      throw ClassifyError(path + ": unknown label set '" + set_name + "'");
    FeatureParams features;
    features.points = in.value<int32_t>();
    features.scale_px = in.value<double>();
    if (features.points < 2 || features.points > 1000 || !(features.scale_px > 0) ||
        !std::isfinite(features.scale_px)) {
      throw ClassifyError(path + ": no valid features");
    }
    const auto count = in.value<uint64_t>();
    if (count < 2 || count > 10000) throw ClassifyError(path + ": no valid class count");
    std::vector<std::string> classes;
    for (uint64_t c = 0; c < count; ++c) {
      classes.push_back(in.text(1000));
      if (classes.back().empty()) throw ClassifyError(path + ": an empty class name");
    }
    const int n = in.value<int32_t>(), total = in.value<int32_t>();
    const double gamma = in.value<double>();
    const int dims = 2 * (features.points - 1);
    if (n != static_cast<int>(count) || total < 1 || !(gamma > 0) || !std::isfinite(gamma))
      throw ClassifyError(path + ": bad svm header");
    const size_t pairs = static_cast<size_t>(n) * (n - 1) / 2;
    const auto labels = in.array<int32_t>(n), nsv = in.array<int32_t>(n);
    const auto rho = in.array<double>(pairs), prob_a = in.array<double>(pairs),
               prob_b = in.array<double>(pairs);
    const uint64_t coefficient_count = static_cast<uint64_t>(n - 1) * total;
    const auto coefficients = in.array<double>(coefficient_count);
    const auto vectors = in.array<double>(static_cast<uint64_t>(total) * dims);
    in.expectEnd();
    if (labels.size() != static_cast<size_t>(n) || nsv.size() != labels.size() ||
        rho.size() != pairs || prob_a.size() != prob_b.size() ||
        (!prob_a.empty() && prob_a.size() != pairs) || coefficients.size() != coefficient_count ||
        vectors.size() != static_cast<size_t>(total) * dims) {
      throw ClassifyError(path + ": arrays of the wrong length");
    }
    if (const char* why = badClassCounts(labels.data(), nsv.data(), n, total))
      throw ClassifyError(path + ": " + why);
    for (double v : vectors) {
      if (!std::isfinite(v)) throw ClassifyError(path + ": a support vector is not finite");
    }
    ModelGuard guard(allocateModel(n, total, dims, gamma, !prob_a.empty()),
                     svm_free_and_destroy_model);
    svm_model* m = *guard;
    std::copy(labels.begin(), labels.end(), m->label);
    std::copy(nsv.begin(), nsv.end(), m->nSV);
    std::copy(rho.begin(), rho.end(), m->rho);
    std::copy(prob_a.begin(), prob_a.end(), m->probA);
    std::copy(prob_b.begin(), prob_b.end(), m->probB);
    for (int k = 0; k < n - 1; ++k)
      std::copy_n(coefficients.begin() + static_cast<size_t>(k) * total, total, m->sv_coef[k]);
    for (int i = 0; i < total; ++i)
      for (int d = 0; d < dims; ++d)
        m->SV[i][d] = {d + 1, vectors[static_cast<size_t>(i) * dims + d]};
    auto model = std::make_unique<Model>();
    model->svm = m;
    *guard = nullptr;
    return StrokeClassifier(std::move(model), classes, parseLabelSet(set_name), features);
  } catch (const core::BinaryFormatError& error) {
    throw ClassifyError(path + ": " + error.what());
  }
}

namespace {

Prediction fromProbabilities(const std::vector<std::string>& classes,
                             const std::vector<int>& labels, const std::vector<double>& probability,
                             int label) {
  Prediction prediction;
  for (size_t i = 0; i < labels.size(); ++i)
    prediction.probabilities.emplace_back(classes[labels[i]], probability[i]);
  std::sort(prediction.probabilities.begin(), prediction.probabilities.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  prediction.type = classes[label];
  for (const auto& [type, p] : prediction.probabilities) {
    if (type == prediction.type) prediction.confidence = p;
  }
  return prediction;
}

}  // namespace

Prediction StrokeClassifier::predict(const std::vector<double>& features) const {
  return predictAll({features}).front();
}

std::vector<Prediction> StrokeClassifier::predictAll(
    const std::vector<std::vector<double>>& strokes) const {
  const detail::RbfPredictor& fast = *model_->fast;
  const size_t dimensions = static_cast<size_t>(2 * (features_.points - 1));
  bool usable = fast.usable();
  for (const auto& features : strokes) usable = usable && features.size() == dimensions;
  std::vector<Prediction> predictions;
  if (!usable) {
    for (const auto& features : strokes) predictions.push_back(predictByLibsvm(features));
    return predictions;
  }
  std::vector<int> labels(model_->svm->nr_class);
  svm_get_labels(model_->svm, labels.data());
  std::vector<std::vector<double>> probabilities;
  const std::vector<int> best = fast.predictProbability(strokes, probabilities);
  for (size_t s = 0; s < strokes.size(); ++s)
    predictions.push_back(fromProbabilities(classes_, labels, probabilities[s], best[s]));
  return predictions;
}

Prediction StrokeClassifier::predictByLibsvm(const std::vector<double>& features) const {
  const std::vector<svm_node> nodes = toNodes(features);
  const int n = model_->svm->nr_class;
  std::vector<int> labels(n);
  svm_get_labels(model_->svm, labels.data());
  if (svm_check_probability_model(model_->svm)) {
    std::vector<double> probability(n);
    const double label = svm_predict_probability(model_->svm, nodes.data(), probability.data());
    return fromProbabilities(classes_, labels, probability, static_cast<int>(label));
  }
  Prediction prediction;
  prediction.type = classes_[static_cast<int>(svm_predict(model_->svm, nodes.data()))];
  prediction.confidence = 1;
  prediction.probabilities = {{prediction.type, 1.0}};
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

  std::vector<std::vector<LabeledStroke>> train(params.folds), test(params.folds);
  for (const auto& s : strokes) {
    const int fold = core::foldOf(s.character, params.folds);
    for (int f = 0; f < params.folds; ++f) (f == fold ? test : train)[f].push_back(s);
  }
  std::vector<std::vector<long>> right(result.grid.size(), std::vector<long>(params.folds, 0));
  // Each (point, fold) is one training.
  try {
    math::parallelFor(result.grid.size() * params.folds, params.threads, [&](size_t job) {
      const size_t point = job / params.folds;
      const int fold = static_cast<int>(job % params.folds);
      if (test[fold].empty()) return;
      SvmParams p = base;
      p.c = result.grid[point].c;
      p.gamma = result.grid[point].gamma;
      const StrokeClassifier model = StrokeClassifier::train(train[fold], p);
      right[point][fold] =
          static_cast<long>(evaluate(model, test[fold]).accuracy() * test[fold].size() + 0.5);
    });
  } catch (const std::exception& error) {
    throw ClassifyError(std::string("grid search: ") + error.what());
  }

  if (result.grid.empty()) throw ClassifyError("grid search over an empty grid");
  result.best = result.grid.front();
  for (size_t i = 0; i < result.grid.size(); ++i) {
    long sum = 0;
    for (long r : right[i]) sum += r;
    result.grid[i].accuracy = static_cast<double>(sum) / static_cast<double>(strokes.size());
    if (result.grid[i].accuracy > result.best.accuracy) result.best = result.grid[i];
  }
  return result;
}

}  // namespace shufa::learn
