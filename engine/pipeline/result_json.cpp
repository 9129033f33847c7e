// result.json (README): a decomposed character's stages and labeled strokes as JSON.
#include "pipeline/result_json.hpp"

#include <cmath>
#include <cstdio>

namespace shufa::pipeline {
namespace {

using nlohmann::json;
using namespace shufa::decompose;

double rounded(double value) { return std::round(value * 100) / 100; }

json roundedList(const std::vector<double>& values) {
  json list = json::array();
  for (double v : values) list.push_back(rounded(v));
  return list;
}

json pointsJson(const std::vector<cv::Point2d>& points) {
  json list = json::array();
  for (const auto& p : points) list.push_back({rounded(p.x), rounded(p.y)});
  return list;
}

json workingPointJson(cv::Point p, const FrameTransform& transform) {
  const cv::Point2d q = transform.toInput(cv::Point2d(p.x, p.y));
  return {rounded(q.x), rounded(q.y)};
}

}  // namespace

json stagesJson(const DecompositionResult& result, const FileReference& reference) {
  const auto& t = result.transform;
  json contours = json::array();
  for (const auto& contour : result.contours) {
    json points = json::array();
    for (const auto& p : contour.points) points.push_back(workingPointJson(p, t));
    contours.push_back({{"hole", contour.is_hole}, {"points", points}});
  }
  json candidates = json::array();
  for (const auto& c : result.candidates) {
    candidates.push_back({{"point", workingPointJson(c.position, t)},
                          {"cross_corner", c.is_cross_corner},
                          {"tangent_ends",
                           {pointsJson({t.toInput(c.tangent_end_previous)}).front(),
                            pointsJson({t.toInput(c.tangent_end_following)}).front()}}});
  }
  json corners = json::array();
  for (const auto& at : result.cross_corners) {
    corners.push_back(workingPointJson(result.contours[at.contour].points[at.index], t));
  }
  json links = json::array();
  for (const auto& link : result.links) {
    links.push_back({{"from", link.from}, {"to", link.to}, {"rule", link.rule}});
  }
  return {{"binary", reference("binary.png")},
          {"working_frame",
           {{"size", result.binary_working.cols},
            {"scale", t.scale},
            {"offset", {t.offset.x, t.offset.y}}}},
          {"contours", contours},
          {"holes", result.hole_count},
          {"candidates", candidates},
          {"cross_corners", corners},
          {"links", links}};
}

std::string maskFileName(const std::string& prefix, size_t stroke) {
  char name[32];
  std::snprintf(name, sizeof name, "stroke_%03zu.png", stroke);
  return prefix + name;
}

json strokesJson(const DecompositionResult& result,
                 const std::vector<learn::Prediction>& predictions, const std::string& prefix,
                 const FileReference& reference) {
  json strokes = json::array();
  for (size_t s = 0; s < result.strokes.size(); ++s) {
    const auto& stroke = result.strokes[s];
    json contour = json::array();
    for (const auto& p : stroke.contour_working) {
      contour.push_back(workingPointJson(p, result.transform));
    }
    strokes.push_back({{"index", s},
                       {"mask", reference(maskFileName(prefix, s))},
                       {"contour", contour},
                       {"skeleton", pointsJson(stroke.skeleton_input)},
                       {"width", roundedList(stroke.width_input)},
                       {"points", pointsJson(stroke.points_input)},
                       {"representation", pointsJson(stroke.representation)},
                       {"label", nullptr},
                       {"type", nullptr},
                       {"confidence", nullptr}});
    if (s < predictions.size()) {
      const auto label = core::paperClassOf(predictions[s].type);
      strokes.back()["label"] = label ? json(*label) : json();
      strokes.back()["type"] = predictions[s].type;
      strokes.back()["confidence"] = std::round(predictions[s].confidence * 1000) / 1000;
    }
  }
  return strokes;
}

std::string characterPrefix(size_t character) {
  return character == 0 ? "" : "char_" + std::to_string(character) + "_";
}

json pageJson(const PageDecomposition& page,
              const std::vector<std::vector<learn::Prediction>>& predictions,
              const FileReference& reference) {
  if (page.characters.empty()) throw DecomposeError("the page holds no character");
  json characters = json::array();
  for (size_t c = 0; c < page.characters.size(); ++c) {
    const cv::Rect box = c < page.boxes.size() ? page.boxes[c] : cv::Rect();
    characters.push_back(
        {{"index", c},
         {"box", {box.x, box.y, box.width, box.height}},
         {"strokes",
          strokesJson(page.characters[c],
                      c < predictions.size() ? predictions[c] : std::vector<learn::Prediction>{},
                      characterPrefix(c), reference)}});
  }
  const DecompositionResult& first = page.characters.front();
  return {{"input", {{"width", first.input_size.width}, {"height", first.input_size.height}}},
          {"overlay", reference("overlay.png")},
          {"strokes", characters.front().at("strokes")},
          {"characters", characters},
          {"page",
           {{"stroke_width", rounded(page.page.stroke_width_px)},
            {"grid_lines_removed", page.page.grid_lines},
            {"grid_turn_deg", rounded(page.page.skew_rad * 180 / CV_PI)},
            {"edge_blur", rounded(page.page.edge_blur_px)}}},
          {"stages", stagesJson(first, reference)}};
}

StoredReading storedReadingOf(const json& document) {
  StoredReading stored;
  try {
    if (document.contains("input"))
      stored.input_px = {document["input"].value("width", 0), document["input"].value("height", 0)};
    for (const auto& character : document.value("characters", json::array())) {
      const json& box = character.at("box");
      stored.boxes_px.emplace_back(box.at(0).get<double>(), box.at(1).get<double>(),
                                   box.at(2).get<double>(), box.at(3).get<double>());
    }
    for (const auto& stroke : document.value("strokes", json::array())) {
      if (!stroke.contains("features")) continue;
      stored.features_by_stroke[stroke.at("index").get<int>()] =
          stroke["features"].get<std::vector<double>>();
    }
  } catch (const json::exception& error) {
    throw DecomposeError(std::string("stored result.json: ") + error.what());
  }
  return stored;
}

}  // namespace shufa::pipeline
