// The CLI's shared first stages: an image decomposed, ordered and classified into the
// planner's input.
#pragma once

#include <string>
#include <vector>

#include "control/plan.hpp"

namespace shufa::cli {

/// Every character of the image at `image_path`, strokes in writing order with their types
/// from the classifier at `classifier_path`; `input_size` (if given) gets the image's size.
std::vector<control::CharacterInput> charactersFromImage(const std::string& image_path,
                                                         const std::string& classifier_path,
                                                         cv::Size* input_size = nullptr);

}  // namespace shufa::cli
