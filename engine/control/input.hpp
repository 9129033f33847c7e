// The planner's input from the earlier stages: decomposed, ordered, classified characters.
#pragma once

#include "control/plan.hpp"
#include "decompose/decompose.hpp"
#include "learn/classify.hpp"

#include <vector>

namespace shufa::control {

/// Each character of a page with its strokes in their current order (order::orderStrokes
/// first), skeletons and widths in input pixels, and types from `predictions` (one list per
/// character, one entry per stroke; missing entries leave the type empty, so that the
/// stroke follows its own skeleton).
std::vector<CharacterInput> charactersOf(
    const decompose::PageDecomposition& page,
    const std::vector<std::vector<learn::Prediction>>& predictions);

}  // namespace shufa::control
