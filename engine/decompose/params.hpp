// DecomposeParams by name: one table of its numeric fields, which the tuner, benchmark
// reports, result.json and the CLI's --param all use.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <variant>
#include <vector>

#include "decompose/decompose.hpp"

namespace shufa::decompose {

/// One field of DecomposeParams: its name in code (within its stage's struct), JSON and on
/// the command line, and the reference to it.
struct ParamField {
  const char* name;
  std::variant<int& (*)(DecomposeParams&), double& (*)(DecomposeParams&),
               bool& (*)(DecomposeParams&)>
      field;
};

/// Every int, double and bool field of DecomposeParams' stages, in declaration order (the
/// method and the deadline are not numbers: "method" is set by name, the deadline by the
/// caller). Names are unique across the stages.
const std::vector<ParamField>& paramFields();

/// Sets the field `name` ("method": "paper" or "bridges"). Throws DecomposeError for an
/// unknown name, a value that is not a number, an int field given a fraction, or a bool
/// field given other than 0 or 1.
void setParam(DecomposeParams& params, const std::string& name, const std::string& value);

/// `NAME=VALUE` as setParam takes it; throws DecomposeError without the '='.
void setParamAssignment(DecomposeParams& params, const std::string& assignment);

/// Every field by name, with "method".
nlohmann::json paramsJson(const DecomposeParams& params);

/// The fields (and "method") that differ from the defaults; empty for the defaults.
nlohmann::json changedParamsJson(const DecomposeParams& params);

}  // namespace shufa::decompose
