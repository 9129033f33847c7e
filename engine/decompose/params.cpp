#include "decompose/params.hpp"

#include <cmath>
#include <cstdlib>

namespace shufa::decompose {

const std::vector<ParamField>& paramFields() {
#define F(name) \
  ParamField { #name, &DecomposeParams::name }
  static const std::vector<ParamField> fields = {
      F(working_size_px),
      F(margin_px),
      F(max_input_megapixels),
      F(max_page_mask_megapixels),
      F(prepare_max_megapixels),
      F(prepare_stroke_width_px),
      F(prepare_min_stroke_width_px),
      F(page_strokes_per_character),
      F(min_component_area_px),
      F(harris_block_size),
      F(harris_aperture),
      F(harris_k),
      F(harris_quality),
      F(harris_min_separation),
      F(tangent_iota_px),
      F(tangent_delta_px),
      F(adjacent_radius_px),
      F(slope_neighbour_px),
      F(min_stroke_area_px),
      F(skeleton_rho_threshold),
      F(points_per_stroke),
      F(corner_baseline_px),
      F(corner_min_turn_rad),
      F(direction_baseline_px),
      F(bridge_max_distance_px),
      F(bridge_distance_scale_px),
      F(bridge_min_ink),
      F(bridge_reversal_penalty),
      F(bridge_min_score),
      F(bridge_weak_turn_rad),
      F(bridge_weak_corner_penalty),
      F(bridge_closing_cost),
      F(bridge_closing_tolerance_rad),
      F(bridge_min_probability),
      F(bridge_model_fold),
      F(y_junction_max_side_px),
      F(cut_joins),
      F(split_branches),
      F(branch_spur_widths),
      F(branch_merge_widths),
      F(branch_reach_widths),
      F(branch_max_bend_rad),
      F(join_axis_tolerance_rad),
      F(join_enclosure_tolerance_rad),
      F(join_max_cut_px),
      F(crossing_blob_max_area_widths2),
      F(crossing_blob_max_span_widths),
      F(crossing_blob_min_touching),
      F(tip_max_area_widths2),
      F(tip_max_span_widths),
      F(rejoin_crossed),
      F(rejoin_max_gap_widths),
      F(rejoin_contact_max_turn_rad),
      F(rejoin_end_max_turn_rad),
      F(rejoin_min_crossed),
      F(rejoin_reach_widths),
      F(clean_photo),
      F(background_kernel_ratio),
      F(background_kernel_strokes),
      F(edge_smoothing_strokes),
      F(noisy_paper_level),
      F(deblur_min_sigma_px),
      F(deblur_sigma_ratio),
      F(deblur_amount),
      F(speck_width_ratio),
      F(grid_max_width_ratio),
      F(grid_min_length_strokes),
      F(grid_min_stroke_width_px),
      F(thin_piece_strokes),
      F(grid_remnant_width_ratio),
      F(character_max_span_ratio),
      F(character_min_ink_ratio),
      F(direction_rise_ratio),
      F(direction_thickness_ratio),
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
    if (const auto* as_int = std::get_if<int DecomposeParams::*>(&field.field)) {
      if (number != std::floor(number) || std::abs(number) > 1e9)
        throw DecomposeError("parameter " + name + " is a whole number, not " + value);
      params.*(*as_int) = static_cast<int>(number);
    } else if (const auto* as_double = std::get_if<double DecomposeParams::*>(&field.field)) {
      params.*(*as_double) = number;
    } else {
      if (number != 0 && number != 1)
        throw DecomposeError("parameter " + name + " is 0 or 1, not " + value);
      params.*std::get<bool DecomposeParams::*>(field.field) = number == 1;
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
  for (const ParamField& field : paramFields()) {
    std::visit([&](auto member) { json[field.name] = params.*member; }, field.field);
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
