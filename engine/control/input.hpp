// The planner's input from the earlier stages: decomposed, ordered, classified characters.
#pragma once

#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

#include "control/plan.hpp"
#include "decompose/decompose.hpp"
#include "learn/classify.hpp"

namespace shufa::control {

/// Each character of a page with its strokes in their current order (order::orderStrokes
/// first), skeletons and widths in input pixels, and types from `predictions` (one list per
/// character, one entry per stroke; missing entries leave the type empty, so that the
/// stroke follows its own skeleton).
std::vector<CharacterInput> charactersOf(
    const decompose::PageDecomposition& page,
    const std::vector<std::vector<learn::Prediction>>& predictions);

/// The same read back from a result.json (pipeline::pageJson; coordinates rounded to 0.01 px
/// there): every entry of "characters" with its box and strokes, a stroke's type from its
/// "type" unless `teacher_types` (stroke index -> type) names one. Teachers label the strokes
/// of a page's first character, so `teacher_types` applies to that character only. Throws
/// PlanError when the document lacks what planning needs.
std::vector<CharacterInput> charactersOf(const nlohmann::json& result_json,
                                         const std::map<int, std::string>& teacher_types = {});

}  // namespace shufa::control
