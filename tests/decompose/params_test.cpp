// DecomposeParams by name: the table covers every numeric field the header declares, and
// sets, reports and refuses as documented.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "decompose/params.hpp"

namespace shufa::decompose {
namespace {

/// The int, double and bool fields of DecomposeParams' stages as the header declares them.
std::vector<std::string> declaredFields() {
  std::ifstream in(std::string(SHUFA_SOURCE_DIR) + "/engine/decompose/decompose.hpp");
  std::stringstream text;
  text << in.rdbuf();
  const std::string header = text.str();
  std::vector<std::string> names;
  for (const char* stage :
       {"PageParams", "PaperParams", "BridgeParams", "BranchParams", "DirectionParams"}) {
    const size_t start = header.find(std::string("struct ") + stage + " {");
    EXPECT_NE(start, std::string::npos) << stage;
    const size_t end = header.find("\n};", start);
    const std::string body = header.substr(start, end - start);
    const std::regex field(R"(\n\s+(int|double|bool)\s+(\w+)\s*=)");
    for (auto it = std::sregex_iterator(body.begin(), body.end(), field);
         it != std::sregex_iterator(); ++it)
      names.push_back((*it)[2]);
  }
  // DecomposeParams itself holds the stages, the method and the deadline, and no number.
  const size_t top = header.find("struct DecomposeParams {");
  const std::string body = header.substr(top, header.find("\n};", top) - top);
  EXPECT_FALSE(std::regex_search(body, std::regex(R"(\n\s+(int|double|bool)\s+\w+\s*=)")));
  return names;
}

TEST(DecomposeParamsByName, TheTableHoldsEveryDeclaredField) {
  const auto declared = declaredFields();
  ASSERT_GT(declared.size(), 60u);
  std::vector<std::string> listed;
  for (const auto& field : paramFields()) listed.push_back(field.name);
  EXPECT_EQ(listed, declared);
}

TEST(DecomposeParamsByName, SetsEachKindAndRefusesWhatIsNot) {
  DecomposeParams params;
  setParam(params, "margin_px", "12");
  setParam(params, "bridge_min_probability", "0.65");
  setParam(params, "rejoin_crossed", "0");
  setParamAssignment(params, "method=paper");
  EXPECT_EQ(params.page.margin_px, 12);
  EXPECT_DOUBLE_EQ(params.bridges.bridge_min_probability, 0.65);
  EXPECT_FALSE(params.bridges.rejoin_crossed);
  EXPECT_EQ(params.method, Method::kPaper);
  EXPECT_THROW(setParam(params, "margin", "3"), DecomposeError);
  EXPECT_THROW(setParam(params, "margin_px", "3.5"), DecomposeError);
  EXPECT_THROW(setParam(params, "margin_px", "3x"), DecomposeError);
  EXPECT_THROW(setParam(params, "harris_k", "nan"), DecomposeError);
  EXPECT_THROW(setParam(params, "rejoin_crossed", "2"), DecomposeError);
  EXPECT_THROW(setParam(params, "method", "fast"), DecomposeError);
  EXPECT_THROW(setParamAssignment(params, "margin_px"), DecomposeError);
  EXPECT_EQ(params.page.margin_px, 12);  // a refused value leaves the field as it was
}

TEST(DecomposeParamsByName, ReportsEveryFieldAndWhatChanged) {
  const DecomposeParams defaults;
  EXPECT_TRUE(changedParamsJson(defaults).empty());
  const nlohmann::json all = paramsJson(defaults);
  EXPECT_EQ(all.size(), paramFields().size() + 1);  // and "method"
  EXPECT_EQ(all["method"], "bridges");
  EXPECT_EQ(all["working_size_px"], 160);
  EXPECT_EQ(all["harris_k"], 0.04);
  EXPECT_EQ(all["cut_joins"], true);
  // Every field set from its own report, changed by one step, comes back changed.
  DecomposeParams changed;
  for (const auto& [name, value] : all.items()) {
    if (name == "method") continue;
    const std::string next = value.is_boolean() ? (value.get<bool>() ? "0" : "1")
                             : value.is_number_integer()
                                 ? std::to_string(value.get<int>() + 1)
                                 : std::to_string(value.get<double>() + 0.5);
    setParam(changed, name, next);
  }
  EXPECT_EQ(changedParamsJson(changed).size(), paramFields().size());
  EXPECT_EQ(paramsJson(changed)["margin_px"], 9);
  EXPECT_EQ(paramsJson(changed)["cut_joins"], false);
}

}  // namespace
}  // namespace shufa::decompose
