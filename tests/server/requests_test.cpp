// The body readers of POST /api/jobs and POST /api/models (server/requests.cpp), which
// fuzz/api_json_fuzzer.cpp also runs.
#include <gtest/gtest.h>

#include "http_util.hpp"
#include "requests.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;

int statusOf(const std::function<void()>& read) {
  try {
    read();
  } catch (const HttpError& error) {
    return error.status;
  }
  return 0;
}

TEST(JobRequest, ReadsLayoutAndAnchors) {
  const control::PlanParams params =
      planParamsFromBody(json::parse(R"({"layout": {"cell_mm": 60, "at": [10, 20], "column": true},
                      "style_anchors": 2})"));
  EXPECT_EQ(params.layout.cell_mm, 60);
  EXPECT_EQ(params.layout.first_cell_mm.x, 10);
  EXPECT_EQ(params.layout.first_cell_mm.y, 20);
  EXPECT_TRUE(params.layout.column);
  EXPECT_EQ(params.style_anchors, 2);
  EXPECT_EQ(planParamsFromBody(json::object()).style_anchors, control::PlanParams{}.style_anchors);
}

TEST(JobRequest, StoredLayoutReadsBackWhatWasStoredAndOlderPlansGetTheDefault) {
  control::Layout layout;
  layout.cell_mm = 55;
  layout.first_cell_mm = {12.5, -3};
  layout.column = true;
  layout.gap_mm = 7;
  layout.margin_ratio = 0.2;
  const control::Layout back = storedLayoutOf({{"layout", layoutJson(layout)}});
  EXPECT_EQ(back.cell_mm, 55);
  EXPECT_EQ(back.first_cell_mm, layout.first_cell_mm);
  EXPECT_TRUE(back.column);
  EXPECT_EQ(back.gap_mm, 7);
  EXPECT_EQ(back.margin_ratio, 0.2);
  const control::Layout older = storedLayoutOf(json::parse(R"({"board": {"cell_mm": 40}})"));
  EXPECT_EQ(older.cell_mm, 40);
  EXPECT_EQ(older.first_cell_mm, control::Layout{}.first_cell_mm);
  EXPECT_EQ(older.column, control::Layout{}.column);
}

// Found by reading the fuzzer's JSON: get<int>() wrapped 2^32 + 1 to 1 and let it through.
TEST(JobRequest, AnchorsBeyondIntAreRefusedNotWrapped) {
  for (const char* text :
       {R"({"style_anchors": 4294967297})", R"({"style_anchors": -4294967295})",
        R"({"style_anchors": 18446744073709551615})", R"({"style_anchors": 0})",
        R"({"style_anchors": 65})", R"({"style_anchors": 2.0})", R"({"style_anchors": "2"})"}) {
    SCOPED_TRACE(text);
    EXPECT_EQ(statusOf([&] { planParamsFromBody(json::parse(text)); }), 400);
  }
  EXPECT_EQ(planParamsFromBody(json::parse(R"({"style_anchors": 64})")).style_anchors, 64);
}

TEST(JobRequest, BadLayoutIs400) {
  for (const char* text :
       {R"({"layout": 3})", R"({"layout": {"cell_mm": 4}})", R"({"layout": {"cell_mm": "60"}})",
        R"({"layout": {"at": [1]}})", R"({"layout": {"at": [1, "2"]}})"}) {
    SCOPED_TRACE(text);
    EXPECT_EQ(statusOf([&] { planParamsFromBody(json::parse(text)); }), 400);
  }
}

TEST(ModelRequest, ReadsEveryFieldAndDropsRepeatedDatasets) {
  const ModelRequest request = readModelRequest(json::parse(
      R"({"name": "mine", "labels": "five", "c": 8, "gamma": 2, "folds": 3, "base": "none",
          "datasets": ["teacher", "0123456789abcdef", "teacher"]})"));
  EXPECT_EQ(request.name, "mine");
  EXPECT_EQ(request.label_set, learn::LabelSet::kPaper);
  EXPECT_EQ(request.svm.c, 8);
  EXPECT_EQ(request.svm.gamma, 2);
  EXPECT_EQ(request.folds, 3);
  EXPECT_EQ(request.base, "none");
  EXPECT_EQ(request.datasets, (std::vector<std::string>{"teacher", "0123456789abcdef"}));
  EXPECT_EQ(readModelRequest(json::object()).datasets, std::vector<std::string>{"teacher"});
}

TEST(ModelRequest, BadFieldsAre400) {
  for (const char* text : {R"({"labels": "seven"})", R"({"c": 0})", R"({"gamma": "1"})",
                           R"({"folds": 11})", R"({"base": "all"})", R"({"datasets": "teacher"})",
                           R"({"datasets": [1]})", R"({"name": 5})"}) {
    SCOPED_TRACE(text);
    EXPECT_EQ(statusOf([&] { readModelRequest(json::parse(text)); }), 400);
  }
  json many = json::array();
  for (int i = 0; i <= static_cast<int>(kMaxDatasetsPerModel); ++i)
    many.push_back(std::to_string(i));
  EXPECT_EQ(statusOf([&] { readModelRequest({{"datasets", many}}); }), 400);
}

}  // namespace
}  // namespace shufa::server
