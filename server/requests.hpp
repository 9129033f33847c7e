// What a route reads from a JSON request body, as plain data: kept apart from the routes so
// that the body readers can be tested and fuzzed without a server (fuzz/api_json_fuzzer.cpp).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "control/plan.hpp"
#include "learn/classify.hpp"

namespace shufa::server {

/// POST /api/jobs: "layout" ({"cell_mm", "at": [u, v], "column"}) and "style_anchors" over
/// the planner's defaults; HttpError 400 naming the field for a bad value.
control::PlanParams planParamsFromBody(const nlohmann::json& body);

/// A job's placement as its stored plan keeps it, for the preview's paper view, and read back
/// from that plan ("layout"; plans stored before it was recorded give the default placement
/// at their board's "cell_mm").
nlohmann::json layoutJson(const control::Layout& layout);
control::Layout storedLayoutOf(const nlohmann::json& plan);

/// POST /api/models: what to train on and how.
struct ModelRequest {
  std::string labels = "full";
  learn::LabelSet label_set = learn::LabelSet::kFull;
  learn::SvmParams svm;
  int folds = 5;
  std::string base = "corpus";                   ///< "corpus" or "none".
  std::vector<std::string> datasets{"teacher"};  ///< Distinct ids, in the order given.
  std::string name;                              ///< Empty: named after what it holds.
};
inline constexpr size_t kMaxDatasetsPerModel = 32;
/// The body of POST /api/models; HttpError 400 naming the field for a bad value.
ModelRequest readModelRequest(const nlohmann::json& body);

}  // namespace shufa::server
