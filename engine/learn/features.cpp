// Label sets and the features a stroke is classified by.
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "core/polyline.hpp"
#include "core/resources.hpp"
#include "learn/classify.hpp"

namespace shufa::learn {

const char* labelSetName(LabelSet set) { return set == LabelSet::kPaper ? "five" : "full"; }

LabelSet parseLabelSet(const std::string& name) {
  if (name == "five") return LabelSet::kPaper;
  if (name == "full") return LabelSet::kFull;
  throw ClassifyError("unknown label set '" + name + "' (available: five, full)");
}

std::vector<double> strokeFeatures(const std::vector<cv::Point2d>& points_working,
                                   const FeatureParams& params) {
  if (points_working.empty()) throw ClassifyError("a stroke without points has no features");
  if (params.scale_px <= 0 || params.points < 2) throw ClassifyError("bad feature parameters");
  const std::vector<cv::Point2d> points = core::resampleEquidistant(points_working, params.points);
  std::vector<double> features;
  features.reserve(2 * (points.size() - 1));
  for (size_t i = 1; i < points.size(); ++i) {
    features.push_back((points[i].x - points[0].x) / params.scale_px);
    features.push_back((points[i].y - points[0].y) / params.scale_px);
  }
  for (double f : features) {
    if (!std::isfinite(f)) throw ClassifyError("a stroke point is not a finite number");
  }
  return features;
}

std::vector<double> strokeFeatures(const decompose::Stroke& stroke, const FeatureParams& params) {
  return strokeFeatures(stroke.skeleton_working, params);
}

std::vector<Prediction> classifyStrokes(const decompose::DecompositionResult& result,
                                        const StrokeClassifier& classifier) {
  std::vector<std::vector<double>> features;
  for (const auto& stroke : result.strokes)
    features.push_back(strokeFeatures(stroke, classifier.featureParams()));
  return features.empty() ? std::vector<Prediction>{} : classifier.predictAll(features);
}

std::string defaultClassifierPath() {
  const auto binary = core::resourcePath("SHUFA_CLASSIFIER_MODEL", "data/stroke-classifier.bin");
  if (std::filesystem::exists(binary)) return binary.string();
  return core::resourcePath("SHUFA_CLASSIFIER_MODEL", "data/stroke-classifier.model").string();
}

std::vector<LabeledStroke> withLabels(const std::vector<LabeledStroke>& strokes, LabelSet set) {
  std::vector<LabeledStroke> kept;
  for (const auto& s : strokes) {
    if (set == LabelSet::kFull) {
      kept.push_back(s);
    } else if (const auto name = core::paperClassOf(s.type)) {
      kept.push_back(s);
      kept.back().type = *name;
    }
  }
  return kept;
}

}  // namespace shufa::learn
