#include "control/input.hpp"

namespace shufa::control {

std::vector<CharacterInput> charactersOf(
    const decompose::PageDecomposition& page,
    const std::vector<std::vector<learn::Prediction>>& predictions) {
  std::vector<CharacterInput> characters;
  for (size_t c = 0; c < page.characters.size(); ++c) {
    CharacterInput character;
    character.box_px = c < page.boxes.size() ? cv::Rect2d(page.boxes[c]) : cv::Rect2d();
    const auto& strokes = page.characters[c].strokes;
    for (size_t s = 0; s < strokes.size(); ++s) {
      StrokeInput stroke;
      stroke.skeleton_px = strokes[s].skeleton_input;
      stroke.width_px = strokes[s].width_input;
      if (c < predictions.size() && s < predictions[c].size()) {
        stroke.type = predictions[c][s].type;
      }
      if (!stroke.skeleton_px.empty()) character.strokes.push_back(std::move(stroke));
    }
    characters.push_back(std::move(character));
  }
  return characters;
}

namespace {

using nlohmann::json;

cv::Point2d pointOf(const json& point) {
  if (!point.is_array() || point.size() != 2 || !point[0].is_number() || !point[1].is_number()) {
    throw PlanError("result.json: a skeleton point is not [x, y]");
  }
  return {point[0].get<double>(), point[1].get<double>()};
}

StrokeInput strokeOf(const json& stroke) {
  StrokeInput input;
  for (const auto& p : stroke.at("skeleton")) input.skeleton_px.push_back(pointOf(p));
  if (const auto width = stroke.find("width"); width != stroke.end() && width->is_array()) {
    for (const auto& w : *width) {
      if (!w.is_number()) throw PlanError("result.json: a stroke width is not a number");
      input.width_px.push_back(w.get<double>());
    }
  }
  if (const auto type = stroke.find("type"); type != stroke.end() && type->is_string()) {
    input.type = type->get<std::string>();
  }
  return input;
}

}  // namespace

std::vector<CharacterInput> charactersOf(const json& result_json,
                                         const std::map<int, std::string>& teacher_types) {
  try {
    std::vector<CharacterInput> characters;
    for (const auto& character : result_json.at("characters")) {
      CharacterInput input;
      const auto& box = character.at("box");
      input.box_px = {box.at(0).get<double>(), box.at(1).get<double>(), box.at(2).get<double>(),
                      box.at(3).get<double>()};
      const bool first = character.value("index", 0) == 0;
      for (const auto& stroke : character.at("strokes")) {
        StrokeInput s = strokeOf(stroke);
        const int index = stroke.value("index", -1);
        if (const auto teacher = teacher_types.find(index);
            first && teacher != teacher_types.end()) {
          s.type = teacher->second;
        }
        if (!s.skeleton_px.empty()) input.strokes.push_back(std::move(s));
      }
      characters.push_back(std::move(input));
    }
    return characters;
  } catch (const json::exception& error) {
    throw PlanError(std::string("result.json: ") + error.what());
  }
}

}  // namespace shufa::control
