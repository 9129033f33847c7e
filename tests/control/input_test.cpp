// The planner's input, from a reading in memory and from its result.json: the same strokes.
#include <gtest/gtest.h>

#include "control/input.hpp"
#include "corpus/corpus.hpp"
#include "pipeline/read_page.hpp"
#include "pipeline/result_json.hpp"

namespace shufa::control {
namespace {

pipeline::PageReading twoCharacterReading(const learn::StrokeClassifier& classifier) {
  const corpus::Corpus corpus(corpus::defaultSources());
  cv::Mat page;
  cv::hconcat(corpus.render("永", 200).outline_image, corpus.render("十", 200).outline_image, page);
  return pipeline::readPage(page, {}, {nullptr, &classifier});
}

TEST(PlanInput, ResultJsonReadsBackAsTheReadingItWasWrittenFrom) {
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
  const pipeline::PageReading reading = twoCharacterReading(classifier);
  ASSERT_EQ(reading.page.characters.size(), 2u);
  const nlohmann::json document = pipeline::pageJson(reading.page, reading.predictions,
                                                     [](const std::string& name) { return name; });
  const auto direct = charactersOf(reading.page, reading.predictions);
  // Through text, as the server stores it.
  const auto read = charactersOf(nlohmann::json::parse(document.dump()));
  ASSERT_EQ(read.size(), direct.size());
  for (size_t c = 0; c < read.size(); ++c) {
    EXPECT_NEAR(read[c].box_px.x, direct[c].box_px.x, 0.005);
    EXPECT_NEAR(read[c].box_px.width, direct[c].box_px.width, 0.005);
    ASSERT_EQ(read[c].strokes.size(), direct[c].strokes.size()) << c;
    for (size_t s = 0; s < read[c].strokes.size(); ++s) {
      const auto &a = read[c].strokes[s], &b = direct[c].strokes[s];
      EXPECT_EQ(a.type, b.type);
      EXPECT_FALSE(a.type.empty());
      ASSERT_EQ(a.skeleton_px.size(), b.skeleton_px.size());
      ASSERT_EQ(a.width_px.size(), b.width_px.size());
      for (size_t i = 0; i < a.skeleton_px.size(); ++i) {
        EXPECT_NEAR(a.skeleton_px[i].x, b.skeleton_px[i].x, 0.005 + 1e-9);
        EXPECT_NEAR(a.skeleton_px[i].y, b.skeleton_px[i].y, 0.005 + 1e-9);
      }
    }
  }
}

TEST(PlanInput, TeacherTypesNameTheFirstCharactersStrokesOnly) {
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
  const pipeline::PageReading reading = twoCharacterReading(classifier);
  const nlohmann::json document = pipeline::pageJson(reading.page, reading.predictions,
                                                     [](const std::string& name) { return name; });
  const auto plain = charactersOf(document);
  const auto taught = charactersOf(document, {{0, "提"}, {1, "横折钩"}});
  ASSERT_EQ(taught.size(), 2u);
  EXPECT_EQ(taught[0].strokes[0].type, "提");
  EXPECT_EQ(taught[0].strokes[1].type, "横折钩");
  for (size_t s = 2; s < taught[0].strokes.size(); ++s)
    EXPECT_EQ(taught[0].strokes[s].type, plain[0].strokes[s].type);
  for (size_t s = 0; s < taught[1].strokes.size(); ++s)
    EXPECT_EQ(taught[1].strokes[s].type, plain[1].strokes[s].type);
}

TEST(PlanInput, AResultJsonWithoutWhatPlanningNeedsIsAPlanError) {
  EXPECT_THROW(charactersOf(nlohmann::json::object()), PlanError);
  EXPECT_THROW(charactersOf(nlohmann::json::parse(R"({"characters": [{"box": [0, 0]}]})")),
               PlanError);
  EXPECT_THROW(charactersOf(nlohmann::json::parse(
                   R"({"characters": [{"box": [0, 0, 9, 9], "strokes": [{"skeleton": [[1]]}]}]})")),
               PlanError);
  const auto empty = charactersOf(nlohmann::json::parse(
      R"({"characters": [{"box": [0, 0, 9, 9], "strokes": [{"skeleton": []}]}]})"));
  ASSERT_EQ(empty.size(), 1u);
  EXPECT_TRUE(empty[0].strokes.empty());  // nothing to write
}

}  // namespace
}  // namespace shufa::control
