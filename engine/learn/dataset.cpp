#include "learn/dataset.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>

#include "core/resources.hpp"
#include "core/vocabulary.hpp"

namespace shufa::learn {
namespace {

/// Features are stroke offsets in character sizes (about -1.2..1.2): a value beyond ten
/// sizes is not a stroke's, and values near the double's range overflow the SVM's kernel.
constexpr double kMaxFeatureMagnitude = 10;

bool isFeatureValue(double value) {
  return std::isfinite(value) && std::abs(value) <= kMaxFeatureMagnitude;
}

using nlohmann::json;

size_t featureCount(const FeatureParams& params) {
  return 2 * static_cast<size_t>(std::max(params.points - 1, 0));
}

std::string lineError(const std::string& origin, size_t line, const std::string& what) {
  return origin + ": line " + std::to_string(line) + ": " + what;
}

}  // namespace

std::vector<std::string> datasetClasses(const std::vector<LabeledStroke>& strokes) {
  std::set<std::string> names;
  for (const auto& s : strokes) names.insert(s.type);
  return {names.begin(), names.end()};
}

json datasetToJson(const std::vector<LabeledStroke>& strokes, const std::string& name) {
  json list = json::array();
  for (const auto& s : strokes) {
    list.push_back({{"type", s.type},
                    {"character", s.character},
                    {"source", s.source},
                    {"features", s.features}});
  }
  return {{"format", "shufa-strokes/1"},
          {"name", name},
          {"classes", datasetClasses(strokes)},
          {"strokes", list}};
}

std::vector<LabeledStroke> datasetFromJson(const json& document, const std::string& origin,
                                           const FeatureParams& params) {
  if (!document.is_object() || !document.contains("strokes") || !document["strokes"].is_array()) {
    throw ClassifyError(origin + ": a data set is an object with a \"strokes\" array");
  }
  if (document.contains("format") && document["format"] != "shufa-strokes/1") {
    const std::string given = document["format"].is_string()
                                  ? "\"" + document["format"].get<std::string>() + "\""
                                  : std::string("of type ") + document["format"].type_name();
    throw ClassifyError(origin + ": unknown format " + given +
                        " (this build reads shufa-strokes/1)");
  }
  const size_t width = featureCount(params);
  std::vector<LabeledStroke> strokes;
  const json& list = document["strokes"];
  for (size_t i = 0; i < list.size(); ++i) {
    const json& item = list[i];
    const std::string where = origin + ": stroke " + std::to_string(i);
    if (!item.is_object()) throw ClassifyError(where + " is not an object");
    LabeledStroke s;
    if (!item.contains("type") || !item["type"].is_string() ||
        item["type"].get<std::string>().empty())
      throw ClassifyError(where + " has no \"type\"");
    s.type = item["type"].get<std::string>();
    if (item.contains("character") && item["character"].is_string())
      s.character = item["character"].get<std::string>();
    if (item.contains("source") && item["source"].is_string())
      s.source = item["source"].get<std::string>();
    const json& features = item.value("features", json());
    if (!features.is_array() || features.size() != width) {
      throw ClassifyError(where + ": \"features\" must be " + std::to_string(width) + " numbers");
    }
    for (const auto& f : features) {
      if (!f.is_number() || !isFeatureValue(f.get<double>()))
        throw ClassifyError(where +
                            ": a feature is not a number within +-10 (features are "
                            "stroke offsets in character sizes)");
      s.features.push_back(f.get<double>());
    }
    strokes.push_back(std::move(s));
  }
  return strokes;
}

std::string toLibsvmText(const std::vector<LabeledStroke>& strokes,
                         const std::vector<std::string>& classes) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(9);
  for (const auto& s : strokes) {
    const auto found = std::find(classes.begin(), classes.end(), s.type);
    if (found == classes.end())
      throw ClassifyError("type \"" + s.type + "\" is not among the data set's classes");
    out << (found - classes.begin()) + 1;
    for (size_t i = 0; i < s.features.size(); ++i) out << ' ' << i + 1 << ':' << s.features[i];
    out << '\n';
  }
  return out.str();
}

std::vector<LabeledStroke> fromLibsvmText(const std::string& text,
                                          const std::vector<std::string>& classes,
                                          const std::string& origin, const std::string& source,
                                          const FeatureParams& params) {
  const size_t width = featureCount(params);
  std::vector<LabeledStroke> strokes;
  std::istringstream in(text);
  std::string line;
  size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::istringstream words(line);
    words.imbue(std::locale::classic());
    std::string word;
    words >> word;
    long label = 0;
    const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), label);
    if (error != std::errc() || end != word.data() + word.size() || label < 1 ||
        label > static_cast<long>(classes.size())) {
      throw ClassifyError(lineError(origin, number,
                                    "the label \"" + word + "\" is not a position 1.." +
                                        std::to_string(classes.size()) + " in the classes"));
    }
    LabeledStroke s;
    s.type = classes[label - 1];
    s.source = source;
    s.features.assign(width, 0.0);
    long previous = 0;
    while (words >> word) {
      const size_t colon = word.find(':');
      long index = 0;
      const auto [index_end, index_error] = std::from_chars(
          word.data(), word.data() + (colon == std::string::npos ? 0 : colon), index);
      if (colon == std::string::npos || index_error != std::errc() ||
          index_end != word.data() + colon || index <= previous ||
          index > static_cast<long>(width)) {
        throw ClassifyError(lineError(
            origin, number,
            "\"" + word + "\" is not INDEX:VALUE with a rising index 1.." + std::to_string(width)));
      }
      char* value_end = nullptr;
      const std::string value_text = word.substr(colon + 1);
      const double value = std::strtod(value_text.c_str(), &value_end);
      if (value_text.empty() || *value_end != '\0' || !isFeatureValue(value)) {
        throw ClassifyError(lineError(origin, number, "\"" + word + "\" has no value within +-10"));
      }
      s.features[index - 1] = value;
      previous = index;
    }
    strokes.push_back(std::move(s));
  }
  return strokes;
}

std::string defaultCorpusDatasetPath() {
  return core::resourcePath("SHUFA_CORPUS_DATASET", "data/stroke-dataset.json").string();
}

CrossValidation crossValidate(const std::vector<LabeledStroke>& strokes, const SvmParams& params,
                              int folds, const std::function<void(int, int)>& progress,
                              const std::function<bool()>& cancelled) {
  if (folds < 2) throw ClassifyError("cross-validation needs at least 2 folds");
  SvmParams p = params;
  p.probability = false;
  std::vector<std::vector<LabeledStroke>> train(folds), test(folds);
  for (const auto& s : strokes) {
    const int fold = core::foldOf(s.character, folds);
    for (int f = 0; f < folds; ++f) (f == fold ? test : train)[f].push_back(s);
  }
  CrossValidation result;
  for (const auto& name : datasetClasses(strokes)) result.confusion.add(name, name);
  for (auto& row : result.confusion.counts) std::fill(row.begin(), row.end(), 0);
  for (int f = 0; f < folds; ++f) {
    if (cancelled && cancelled()) throw TrainingCancelled();
    if (!test[f].empty() && datasetClasses(train[f]).size() >= 2) {
      const StrokeClassifier model = StrokeClassifier::train(train[f], p);
      for (const auto& s : test[f]) result.confusion.add(s.type, model.predict(s.features).type);
      ++result.folds;
    }
    if (progress) progress(f + 1, folds);
  }
  if (result.folds == 0) {
    throw ClassifyError(
        "no fold could be trained: the strokes need at least two characters and "
        "two types outside each fold");
  }
  result.accuracy = result.confusion.accuracy();
  return result;
}

json confusionJson(const ConfusionMatrix& matrix) {
  std::vector<size_t> order(matrix.classes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return matrix.classes[a] < matrix.classes[b]; });
  json classes = json::array(), counts = json::array();
  for (size_t t : order) {
    classes.push_back(matrix.classes[t]);
    json row = json::array();
    for (size_t p : order) row.push_back(matrix.counts[t][p]);
    counts.push_back(row);
  }
  return {{"classes", classes}, {"counts", counts}};
}

}  // namespace shufa::learn
