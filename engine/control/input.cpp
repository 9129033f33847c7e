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

}  // namespace shufa::control
