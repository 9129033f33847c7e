#include "decompose/params.hpp"

#include <cmath>
#include <cstdlib>

namespace shufa::decompose {

const std::vector<ParamField>& paramFields() {
  // Each field's accessor: the stage's struct, then the field.
#define F(stage, name)                                                                   \
  ParamField {                                                                           \
#name, +[](DecomposeParams & p) -> decltype((p.stage.name)) { return p.stage.name; } \
  }
  static const std::vector<ParamField> fields = {
      F(page, working_size_px),
      F(page, margin_px),
      F(page, max_input_megapixels),
      F(page, max_page_mask_megapixels),
      F(page, prepare_max_megapixels),
      F(page, prepare_stroke_width_px),
      F(page, prepare_min_stroke_width_px),
      F(page, page_strokes_per_character),
      F(page, min_component_area_px),
      F(page, clean_photo),
      F(page, background_kernel_ratio),
      F(page, background_kernel_strokes),
      F(page, edge_smoothing_strokes),
      F(page, noisy_paper_level),
      F(page, deblur_min_sigma_px),
      F(page, deblur_sigma_ratio),
      F(page, deblur_amount),
      F(page, speck_width_ratio),
      F(page, grid_max_width_ratio),
      F(page, grid_min_length_strokes),
      F(page, grid_min_stroke_width_px),
      F(page, thin_piece_strokes),
      F(page, grid_remnant_width_ratio),
      F(page, character_max_span_ratio),
      F(page, character_min_ink_ratio),
      F(paper, harris_block_size),
      F(paper, harris_aperture),
      F(paper, harris_k),
      F(paper, harris_quality),
      F(paper, harris_min_separation),
      F(paper, tangent_iota_px),
      F(paper, tangent_delta_px),
      F(paper, adjacent_radius_px),
      F(paper, slope_neighbour_px),
      F(paper, min_stroke_area_px),
      F(paper, skeleton_rho_threshold),
      F(paper, points_per_stroke),
      F(bridges, corner_baseline_px),
      F(bridges, corner_min_turn_rad),
      F(bridges, direction_baseline_px),
      F(bridges, bridge_max_distance_px),
      F(bridges, bridge_distance_scale_px),
      F(bridges, bridge_min_ink),
      F(bridges, bridge_reversal_penalty),
      F(bridges, bridge_min_score),
      F(bridges, bridge_weak_turn_rad),
      F(bridges, bridge_weak_corner_penalty),
      F(bridges, bridge_closing_cost),
      F(bridges, bridge_closing_tolerance_rad),
      F(bridges, bridge_min_probability),
      F(bridges, bridge_model_fold),
      F(bridges, y_junction_max_side_px),
      F(bridges, cut_joins),
      F(bridges, join_axis_tolerance_rad),
      F(bridges, join_enclosure_tolerance_rad),
      F(bridges, join_max_cut_px),
      F(bridges, crossing_blob_max_area_widths2),
      F(bridges, crossing_blob_max_span_widths),
      F(bridges, crossing_blob_min_touching),
      F(bridges, tip_max_area_widths2),
      F(bridges, tip_max_span_widths),
      F(bridges, rejoin_crossed),
      F(bridges, rejoin_max_gap_widths),
      F(bridges, rejoin_contact_max_turn_rad),
      F(bridges, rejoin_end_max_turn_rad),
      F(bridges, rejoin_min_crossed),
      F(bridges, rejoin_reach_widths),
      F(branches, split_branches),
      F(branches, branch_spur_widths),
      F(branches, branch_merge_widths),
      F(branches, branch_reach_widths),
      F(branches, branch_max_bend_rad),
      F(direction, direction_rise_ratio),
      F(direction, direction_thickness_ratio),
  };
#undef F
  return fields;
}

namespace {

double numberOf(const std::string& name, const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value))
    throw DecomposeError("parameter " + name + ": '" + text + "' is not a number");
  return value;
}

}  // namespace

void setParam(DecomposeParams& params, const std::string& name, const std::string& value) {
  if (name == "method") {
    params.method = parseMethod(value);
    return;
  }
  for (const ParamField& field : paramFields()) {
    if (name != field.name) continue;
    const double number = numberOf(name, value);
    if (const auto* as_int = std::get_if<int& (*)(DecomposeParams&)>(&field.field)) {
      if (number != std::floor(number) || std::abs(number) > 1e9)
        throw DecomposeError("parameter " + name + " is a whole number, not " + value);
      (*as_int)(params) = static_cast<int>(number);
    } else if (const auto* as_double = std::get_if<double& (*)(DecomposeParams&)>(&field.field)) {
      (*as_double)(params) = number;
    } else {
      if (number != 0 && number != 1)
        throw DecomposeError("parameter " + name + " is 0 or 1, not " + value);
      std::get<bool& (*)(DecomposeParams&)>(field.field)(params) = number == 1;
    }
    return;
  }
  throw DecomposeError("unknown parameter '" + name + "' (shufa decompose --help lists them)");
}

void setParamAssignment(DecomposeParams& params, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw DecomposeError("a parameter is NAME=VALUE, not '" + assignment + "'");
  setParam(params, assignment.substr(0, eq), assignment.substr(eq + 1));
}

nlohmann::json paramsJson(const DecomposeParams& params) {
  nlohmann::json json = {{"method", methodName(params.method)}};
  DecomposeParams copy = params;  // the accessors give references into a non-const one
  for (const ParamField& field : paramFields()) {
    std::visit([&](auto access) { json[field.name] = access(copy); }, field.field);
  }
  return json;
}

nlohmann::json changedParamsJson(const DecomposeParams& params) {
  const nlohmann::json defaults = paramsJson(DecomposeParams{});
  const nlohmann::json given = paramsJson(params);
  nlohmann::json changed = nlohmann::json::object();
  for (const auto& [name, value] : given.items()) {
    if (defaults.at(name) != value) changed[name] = value;
  }
  return changed;
}

}  // namespace shufa::decompose
