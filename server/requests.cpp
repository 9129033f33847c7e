#include "requests.hpp"

#include <algorithm>
#include <cstdint>

#include "http_util.hpp"

namespace shufa::server {

using nlohmann::json;

control::PlanParams planParamsFromBody(const json& body) {
  control::PlanParams params;
  if (body.contains("layout")) {
    const json& layout = body["layout"];
    if (!layout.is_object()) throw HttpError(400, "\"layout\" must be an object");
    if (layout.contains("cell_mm")) {
      if (!layout["cell_mm"].is_number() || !(layout["cell_mm"].get<double>() >= 5) ||
          layout["cell_mm"].get<double>() > 2000) {
        throw HttpError(400, "layout.cell_mm must be a number in [5, 2000]");
      }
      params.layout.cell_mm = layout["cell_mm"].get<double>();
    }
    if (layout.contains("at")) {
      const json& at = layout["at"];
      if (!at.is_array() || at.size() != 2 || !at[0].is_number() || !at[1].is_number()) {
        throw HttpError(400, "layout.at must be [u, v] in millimetres");
      }
      params.layout.first_cell_mm = {at[0].get<double>(), at[1].get<double>()};
    }
    if (layout.contains("column")) {
      if (!layout["column"].is_boolean()) throw HttpError(400, "layout.column is true or false");
      params.layout.column = layout["column"].get<bool>();
    }
  }
  if (body.contains("style_anchors")) {
    const json& anchors = body["style_anchors"];
    // Compared as the JSON's own 64-bit integer: get<int>() wraps 4294967297 to 1.
    const bool in_range =
        anchors.is_number_unsigned()
            ? anchors.get<std::uint64_t>() >= 1 && anchors.get<std::uint64_t>() <= 64
            : anchors.is_number_integer() && anchors.get<std::int64_t>() >= 1 &&
                  anchors.get<std::int64_t>() <= 64;
    if (!in_range) throw HttpError(400, "\"style_anchors\" must be an integer in [1, 64]");
    params.style_anchors = static_cast<int>(anchors.get<std::int64_t>());
  }
  return params;
}

json layoutJson(const control::Layout& layout) {
  return {{"cell_mm", layout.cell_mm},
          {"at", {layout.first_cell_mm.x, layout.first_cell_mm.y}},
          {"column", layout.column},
          {"gap_mm", layout.gap_mm},
          {"margin_ratio", layout.margin_ratio}};
}

control::Layout storedLayoutOf(const json& plan) {
  control::Layout layout;
  if (!plan.contains("layout")) {
    if (plan.contains("board")) layout.cell_mm = plan["board"].value("cell_mm", layout.cell_mm);
    return layout;
  }
  const json& stored = plan["layout"];
  layout.cell_mm = stored.value("cell_mm", layout.cell_mm);
  layout.first_cell_mm = {stored.at("at").at(0).get<double>(), stored.at("at").at(1).get<double>()};
  layout.column = stored.value("column", layout.column);
  layout.gap_mm = stored.value("gap_mm", layout.gap_mm);
  layout.margin_ratio = stored.value("margin_ratio", layout.margin_ratio);
  return layout;
}

ModelRequest readModelRequest(const json& body) {
  ModelRequest request;
  request.labels = stringField(body, "labels", "full");
  try {
    request.label_set = learn::parseLabelSet(request.labels);
  } catch (const learn::ClassifyError& error) {
    throw HttpError(400, error.what());
  }
  request.svm.c = numberField(body, "c", 32, 1e-6, 1e6);
  request.svm.gamma = numberField(body, "gamma", 16, 1e-6, 1e6);
  request.folds = static_cast<int>(numberField(body, "folds", 5, 0, 10));
  request.base = stringField(body, "base", "corpus");
  if (request.base != "corpus" && request.base != "none")
    throw HttpError(400, "\"base\" is corpus or none");
  if (body.contains("datasets")) {
    if (!body["datasets"].is_array()) throw HttpError(400, "\"datasets\" is an array of ids");
    request.datasets.clear();
    for (const auto& d : body["datasets"]) {
      if (!d.is_string()) throw HttpError(400, "\"datasets\" is an array of ids");
      if (std::find(request.datasets.begin(), request.datasets.end(), d.get<std::string>()) ==
          request.datasets.end())
        request.datasets.push_back(d.get<std::string>());
    }
    if (request.datasets.size() > kMaxDatasetsPerModel)
      throw HttpError(400, "at most " + std::to_string(kMaxDatasetsPerModel) + " data sets");
  }
  request.name = stringField(body, "name", "");
  if (request.name.size() > 200) throw HttpError(400, "\"name\" is at most 200 bytes");
  return request;
}

}  // namespace shufa::server
