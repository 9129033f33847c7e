// Data sets of labeled strokes (JSON and libsvm text) and cross-validation by character.
#include "learn/dataset.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace shufa::learn {
namespace {

using nlohmann::json;

/// A stroke of `type` from character `character`: a straight line whose direction the type
/// picks (horizontal or vertical), with a small per-character wobble.
LabeledStroke line(const std::string& type, const std::string& character, double wobble) {
  LabeledStroke s;
  s.type = type;
  s.character = character;
  s.source = "test";
  for (int i = 1; i < 15; ++i) {
    const double along = i / 14.0 * 0.6, across = wobble * std::sin(i);
    s.features.push_back(type == "横" ? along : across);
    s.features.push_back(type == "横" ? across : along);
  }
  return s;
}

std::vector<LabeledStroke> twoTypes(int characters) {
  std::vector<LabeledStroke> strokes;
  for (int c = 0; c < characters; ++c) {
    const std::string name = "c" + std::to_string(c);
    strokes.push_back(line("横", name, 0.01 * (c % 5)));
    strokes.push_back(line("竖", name, 0.01 * (c % 3)));
  }
  return strokes;
}

TEST(DatasetJson, RoundTripsTypesCharactersAndFeatures) {
  const auto strokes = twoTypes(3);
  const json document = datasetToJson(strokes, "test");
  EXPECT_EQ(document["format"], "shufa-strokes/1");
  EXPECT_EQ(document["classes"], json({"横", "竖"}));
  const auto back = datasetFromJson(json::parse(document.dump()), "test");
  ASSERT_EQ(back.size(), strokes.size());
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].type, strokes[i].type);
    EXPECT_EQ(back[i].character, strokes[i].character);
    EXPECT_EQ(back[i].features, strokes[i].features);
  }
}

TEST(DatasetJson, RefusesWhatCannotBeTrainedOnNamingTheStroke) {
  json document = datasetToJson(twoTypes(2), "test");
  json short_features = document;
  short_features["strokes"][2]["features"].erase(0);
  EXPECT_THROW(
      {
        try {
          datasetFromJson(short_features, "upload");
        } catch (const ClassifyError& error) {
          EXPECT_NE(std::string(error.what()).find("upload: stroke 2"), std::string::npos);
          throw;
        }
      },
      ClassifyError);
  json no_type = document;
  no_type["strokes"][0].erase("type");
  EXPECT_THROW(datasetFromJson(no_type, "x"), ClassifyError);
  json text_feature = document;
  text_feature["strokes"][1]["features"][3] = "0.5";
  EXPECT_THROW(datasetFromJson(text_feature, "x"), ClassifyError);
  json other_format = document;
  other_format["format"] = "something/2";
  EXPECT_THROW(datasetFromJson(other_format, "x"), ClassifyError);
  EXPECT_THROW(datasetFromJson(json::array(), "x"), ClassifyError);
}

TEST(DatasetLibsvm, RoundTripsWithLabelsAsPositionsInTheClasses) {
  const auto strokes = twoTypes(4);
  const std::vector<std::string> classes = {"竖", "横"};
  const std::string text = toLibsvmText(strokes, classes);
  // The first stroke is 横: position 2 in these classes.
  EXPECT_EQ(text.rfind("2 1:", 0), 0u) << text.substr(0, 40);
  const auto back = fromLibsvmText(text, classes, "file", "import");
  ASSERT_EQ(back.size(), strokes.size());
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].type, strokes[i].type);
    EXPECT_EQ(back[i].source, "import");
    ASSERT_EQ(back[i].features.size(), 28u);
    for (size_t f = 0; f < 28; ++f) EXPECT_NEAR(back[i].features[f], strokes[i].features[f], 1e-8);
  }
  EXPECT_THROW(toLibsvmText(strokes, {"横"}), ClassifyError);
}

TEST(DatasetLibsvm, SparseLinesLeaveMissingFeaturesZero) {
  const auto strokes = fromLibsvmText("1 3:0.5 28:-1\n\n2 1:1e-3\r\n", {"点", "提"}, "f", "import");
  ASSERT_EQ(strokes.size(), 2u);
  EXPECT_EQ(strokes[0].type, "点");
  EXPECT_EQ(strokes[0].features[2], 0.5);
  EXPECT_EQ(strokes[0].features[27], -1);
  EXPECT_EQ(strokes[0].features[0], 0);
  EXPECT_EQ(strokes[1].type, "提");
  EXPECT_EQ(strokes[1].features[0], 1e-3);
}

TEST(DatasetLibsvm, BadLinesAreRefusedWithTheirNumber) {
  const std::vector<std::string> classes = {"横", "竖"};
  for (const std::string bad : {"3 1:0", "0 1:0", "x 1:0", "1 2:0 1:0", "1 29:0", "1 1:nan",
                                 "1 1:inf", "1 1:", "1 a:1", "1 1"}) {
    try {
      fromLibsvmText("1 1:0\n" + bad + "\n", classes, "f.txt", "import");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const ClassifyError& error) {
      EXPECT_NE(std::string(error.what()).find("f.txt: line 2"), std::string::npos)
          << bad << ": " << error.what();
    }
  }
}

TEST(CrossValidation, SeparableTypesAreAllRightAndEveryStrokeIsCounted) {
  const auto strokes = twoTypes(20);
  int calls = 0;
  const auto result = crossValidate(strokes, SvmParams{8, 1, false}, 4, [&](int done, int total) {
    EXPECT_EQ(total, 4);
    EXPECT_EQ(done, ++calls);
  });
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(result.folds, 4);
  EXPECT_EQ(result.confusion.total(), static_cast<long>(strokes.size()));
  EXPECT_DOUBLE_EQ(result.accuracy, 1.0);
  const json confusion = confusionJson(result.confusion);
  EXPECT_EQ(confusion["classes"], json({"横", "竖"}));
  EXPECT_EQ(confusion["counts"], json({{20, 0}, {0, 20}}));
}

TEST(CrossValidation, ConfusedTypesShowOffTheDiagonal) {
  // Two names for the same shape: the classifier cannot tell them apart.
  auto strokes = twoTypes(20);
  for (size_t i = 0; i < strokes.size(); i += 4) strokes[i].type = "提";
  const auto result = crossValidate(strokes, SvmParams{8, 1, false}, 4);
  EXPECT_LT(result.accuracy, 0.95);
  const json confusion = confusionJson(result.confusion);
  long off_diagonal = 0;
  for (size_t t = 0; t < confusion["counts"].size(); ++t)
    for (size_t p = 0; p < confusion["counts"].size(); ++p)
      if (t != p) off_diagonal += confusion["counts"][t][p].get<long>();
  EXPECT_GT(off_diagonal, 0);
}

TEST(CrossValidation, CancelStopsBeforeTheNextFold) {
  int asked = 0;
  EXPECT_THROW(
      crossValidate(twoTypes(10), SvmParams{8, 1, false}, 5, {}, [&] { return ++asked > 2; }),
      ClassifyError);
  EXPECT_EQ(asked, 3);
}

TEST(CrossValidation, NeedsTwoFoldsAndTrainableFolds) {
  EXPECT_THROW(crossValidate(twoTypes(10), {}, 1), ClassifyError);
  // One character: every fold either has no test strokes or nothing to train on.
  EXPECT_THROW(crossValidate(twoTypes(1), {}, 3), ClassifyError);
}

}  // namespace
}  // namespace shufa::learn
