#include "eval/classify_bench.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <random>

#include "order/order.hpp"

namespace shufa::eval {
namespace {

using Strokes = std::vector<learn::LabeledStroke>;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Split {
  Strokes train, test;
};

Split byFold(const Strokes& strokes, int test_fold) {
  Split split;
  for (const auto& s : strokes) {
    (core::foldOf(s.character, 5) == test_fold ? split.test : split.train).push_back(s);
  }
  return split;
}

Strokes joined(const Strokes& a, const Strokes& b) {
  Strokes all = a;
  all.insert(all.end(), b.begin(), b.end());
  return all;
}

/// Trains on `train` and measures on each named test set.
nlohmann::json trainAndMeasure(const Strokes& train,
                               const std::vector<std::pair<std::string, const Strokes*>>& tests,
                               const learn::SvmParams& svm, learn::LabelSet set) {
  const auto start = Clock::now();
  const auto model = learn::StrokeClassifier::train(train, svm, set);
  nlohmann::json report = {{"training_seconds", secondsSince(start)},
                           {"training_strokes", train.size()},
                           {"support_vectors", model.supportVectors()},
                           {"c", svm.c},
                           {"gamma", svm.gamma}};
  long predicted = 0;
  const auto predict_start = Clock::now();
  for (const auto& [name, strokes] : tests) {
    report[name] = confusionJson(learn::evaluate(model, *strokes));
    predicted += static_cast<long>(strokes->size());
  }
  report["predict_us_per_stroke"] = predicted ? secondsSince(predict_start) * 1e6 / predicted : 0;
  return report;
}

/// The paper's protocol: a few strokes per class drawn at random for training and others
/// for testing (five classes, medians).
nlohmann::json paperProtocol(const Strokes& five_medians, const ClassifyBenchOptions& options) {
  std::map<std::string, Strokes> by_class;
  for (const auto& s : five_medians) by_class[s.type].push_back(s);
  std::mt19937 random(options.seed);
  Strokes train, test;
  for (auto& [type, strokes] : by_class) {
    std::shuffle(strokes.begin(), strokes.end(), random);
    const size_t need = options.paper_train_per_class + options.paper_test_per_class;
    if (strokes.size() < need) continue;
    train.insert(train.end(), strokes.begin(), strokes.begin() + options.paper_train_per_class);
    test.insert(test.end(), strokes.begin() + options.paper_train_per_class,
                strokes.begin() + need);
  }
  nlohmann::json report;
  report["ours"] = trainAndMeasure(train, {{"test", &test}}, options.svm, learn::LabelSet::kPaper);
  report["paper_parameters"] =
      trainAndMeasure(train, {{"test", &test}}, learn::SvmParams{1, 0.04}, learn::LabelSet::kPaper);
  report["train_per_class"] = options.paper_train_per_class;
  report["test_per_class"] = options.paper_test_per_class;
  return report;
}

}  // namespace

nlohmann::json confusionJson(const learn::ConfusionMatrix& matrix) {
  nlohmann::json recall = nlohmann::json::object();
  for (const auto& c : matrix.classes) {
    if (const auto r = matrix.recall(c)) recall[c] = *r;
  }
  return {{"accuracy", matrix.accuracy()},
          {"strokes", matrix.total()},
          {"per_class_recall", recall},
          {"confusion", {{"classes", matrix.classes}, {"counts", matrix.counts}}}};
}

nlohmann::json runClassifyBench(const ClassifyData& data, const ClassifyBenchOptions& options) {
  nlohmann::json report = {
      {"characters", data.characters},
      {"test_fold", options.test_fold},
      {"trained_on",
       {{"medians", options.train_medians}, {"decomposed", options.train_decomposed}}},
      {"folds", 5},
      {"strokes",
       {{"medians", data.medians.size()},
        {"decomposed", data.decomposed.size()},
        {"unmatched", data.unmatched_strokes}}}};
  for (auto set : {learn::LabelSet::kPaper, learn::LabelSet::kFull}) {
    const Split medians = byFold(learn::withLabels(data.medians, set), options.test_fold);
    const Split decomposed = byFold(learn::withLabels(data.decomposed, set), options.test_fold);
    // As the paper does: decomposed strokes and the stored (here: ground-truth) strokes train.
    Strokes train;
    if (options.train_medians) train = medians.train;
    if (options.train_decomposed) train = joined(train, decomposed.train);
    report[learn::labelSetName(set)] = trainAndMeasure(
        train, {{"medians", &medians.test}, {"end_to_end", &decomposed.test}}, options.svm, set);
  }
  report["paper_protocol"] =
      paperProtocol(learn::withLabels(data.medians, learn::LabelSet::kPaper), options);
  return report;
}

}  // namespace shufa::eval
