// Stroke names from the default classifier, through `shufa decompose` and `shufa classify`.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "cli/cli_run.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using shufa::test::shufa;

const std::string kSample = std::string(SHUFA_SOURCE_DIR) + "/assets/samples/yong.png";

fs::path freshDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("shufa_classify_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

json readJson(const fs::path& path) {
  std::ifstream in(path);
  return json::parse(in);
}

// 永 in cnchar's names, in writing order: 点, 横折钩, 横撇|横钩, 撇, 捺.
TEST(ClassifyCli, DecomposeNamesTheStrokesOfYong) {
  const fs::path dir = freshDir("yong");
  const auto run = shufa("decompose " + kSample + " --out " + dir.string());
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const json strokes = readJson(dir / "result.json")["strokes"];
  fs::remove_all(dir);
  ASSERT_EQ(strokes.size(), 5u);
  const std::vector<std::string> truth = {"点", "横折钩", "横撇|横钩", "撇", "捺"};
  int right = 0;
  for (size_t i = 0; i < strokes.size(); ++i) {
    ASSERT_TRUE(strokes[i]["type"].is_string());
    const double confidence = strokes[i]["confidence"].get<double>();
    EXPECT_GT(confidence, 0);
    EXPECT_LE(confidence, 1);
    right += strokes[i]["type"] == truth[i];
  }
  EXPECT_GE(right, 4);
  // The five-class label where the type is one of the five, null for the folded strokes.
  EXPECT_EQ(strokes[0]["label"], "point");
  EXPECT_TRUE(strokes[1]["label"].is_null());
  EXPECT_EQ(strokes[4]["label"], "right-falling");
}

TEST(ClassifyCli, NoLabelsLeavesThemNull) {
  const fs::path dir = freshDir("nolabels");
  const auto run = shufa("decompose " + kSample + " --out " + dir.string() + " --no-labels");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const json strokes = readJson(dir / "result.json")["strokes"];
  fs::remove_all(dir);
  for (const auto& s : strokes) {
    EXPECT_TRUE(s["type"].is_null());
    EXPECT_TRUE(s["label"].is_null());
    EXPECT_TRUE(s["confidence"].is_null());
  }
}

TEST(ClassifyCli, MissingClassifierIsOneLineNamingIt) {
  const fs::path dir = freshDir("missing");
  const auto run =
      shufa("decompose " + kSample + " --out " + dir.string() + " --classifier /no/such.model");
  fs::remove_all(dir);
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.error.find("/no/such.model"), std::string::npos) << run.error;
  EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
}

// `shufa model convert` writes the binary form, which `--classifier` then reads: the same
// names as from the text form. Wrong command lines exit 2, unreadable files 1, one line each.
TEST(ClassifyCli, ModelConvertWritesABinaryClassifierThatNamesTheSameStrokes) {
  const fs::path dir = freshDir("convert");
  fs::create_directories(dir);
  const fs::path binary = dir / "c.bin";
  const auto data = fs::path(SHUFA_BINARY).parent_path().parent_path() / "data";
  const auto convert =
      shufa("model convert classifier " + (data / "stroke-classifier.model").string() + " --out " +
            binary.string());
  ASSERT_EQ(convert.exit_code, 0) << convert.error;
  const auto from_text = shufa("decompose " + kSample + " --out " + (dir / "t").string() +
                               " --classifier " + (data / "stroke-classifier.model").string());
  const auto from_binary = shufa("decompose " + kSample + " --out " + (dir / "b").string() +
                                 " --classifier " + binary.string());
  ASSERT_EQ(from_text.exit_code, 0) << from_text.error;
  ASSERT_EQ(from_binary.exit_code, 0) << from_binary.error;
  const json a = readJson(dir / "t" / "result.json"), b = readJson(dir / "b" / "result.json");
  ASSERT_EQ(a["strokes"].size(), b["strokes"].size());
  for (size_t s = 0; s < a["strokes"].size(); ++s) {
    EXPECT_EQ(a["strokes"][s]["type"], b["strokes"][s]["type"]) << s;
    EXPECT_EQ(a["strokes"][s]["confidence"], b["strokes"][s]["confidence"]) << s;
  }
  for (const std::string wrong : {"model", "model convert", "model convert style a --out b",
                                  "model convert order a", "model convert order a --bad x"}) {
    const auto run = shufa(wrong);
    EXPECT_EQ(run.exit_code, 2) << wrong;
    EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
  }
  const auto missing = shufa("model convert order /no/such.yml.gz --out " + binary.string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.error.find("/no/such.yml.gz"), std::string::npos) << missing.error;
  EXPECT_EQ(std::count(missing.error.begin(), missing.error.end(), '\n'), 1) << missing.error;
  fs::remove_all(dir);
}

TEST(ClassifyCli, TrainOrderRefusesUnknownExampleSourcesInOneLine) {
  const fs::path dir = freshDir("order");
  const auto run =
      shufa("train order --out " + (dir / "m.yml.gz").string() + " --examples photos --threads 2");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.error.find("--examples"), std::string::npos) << run.error;
  EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
  EXPECT_FALSE(fs::exists(dir / "m.yml.gz"));
  fs::remove_all(dir);
}

TEST(ClassifyCli, TrainBridgesWritesTheTreesAndHeldOutFigures) {
  const fs::path dir = freshDir("bridges");
  fs::create_directories(dir);
  const fs::path source = dir / "trees.inc";
  const auto run =
      shufa("train bridges --top 40 --trees 3 --depth 4 --min-samples 5 --out " + source.string());
  ASSERT_EQ(run.exit_code, 0) << run.error;
  std::ifstream file(source);
  const std::string text((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("constexpr float kBridgeTreeNodes[][5]"), std::string::npos);
  EXPECT_NE(text.find("kBridgeFoldBegin"), std::string::npos);
  const json report = json::parse(run.output);
  EXPECT_GT(report["examples"].get<int>(), 100);
  EXPECT_GT(report["held_out_accuracy"].get<double>(), 0.5);
  EXPECT_LE(report["held_out_accuracy"].get<double>(), 1.0);
  fs::remove_all(dir);
}

TEST(ClassifyCli, TrainBridgesKeepsRareCharactersOutInOneLine) {
  const fs::path dir = freshDir("bridges-rare");
  const auto run = shufa("train bridges --top 5000 --out " + (dir / "t.inc").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.error.find("--top"), std::string::npos) << run.error;
  EXPECT_EQ(std::count(run.error.begin(), run.error.end(), '\n'), 1) << run.error;
  EXPECT_FALSE(fs::exists(dir / "t.inc"));
  fs::remove_all(dir);
}

TEST(ClassifyCli, ClassifyPrintsTypesLabelsAndAlternatives) {
  const auto run = shufa("classify " + kSample);
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const json report = json::parse(run.output);
  ASSERT_EQ(report["strokes"].size(), 5u);
  const std::set<std::string> five = {"horizontal", "vertical", "left-falling", "right-falling",
                                      "point"};
  for (const auto& s : report["strokes"]) {
    if (!s["label"].is_null()) {
      EXPECT_TRUE(five.count(s["label"].get<std::string>()));
    }
    ASSERT_FALSE(s["top"].empty());
    EXPECT_EQ(s["top"][0]["type"], s["type"]);
    for (size_t k = 1; k < s["top"].size(); ++k) {
      EXPECT_LE(s["top"][k]["probability"].get<double>(),
                s["top"][k - 1]["probability"].get<double>());
    }
  }
}

TEST(ClassifyCli, TrainingTakesAStylesStrokesToo) {
  const fs::path dir = freshDir("train");
  fs::create_directories(dir);
  auto strokes = [&](const std::string& extra) {
    const auto run = shufa("train classifier --labels five --top 40 --sources decomposed --out " +
                           (dir / "m.model").string() + extra);
    EXPECT_EQ(run.exit_code, 0) << run.error;
    return json::parse(run.output)["strokes"].get<int>();
  };
  const int alone = strokes("");
  // kai-mean holds six types of the five classes: 横 竖 撇 捺 点 点2.
  EXPECT_EQ(strokes(" --style kai-mean"), alone + 6);
  fs::remove_all(dir);
}

TEST(ClassifyCli, BadArgumentsExitTwo) {
  EXPECT_EQ(shufa("classify").exit_code, 2);
  EXPECT_EQ(shufa("classify a.png b.png").exit_code, 2);
  EXPECT_EQ(shufa("train classifier --out x --top 3501").exit_code, 2);
  EXPECT_EQ(shufa("train classifier --out x --c -1").exit_code, 2);
  EXPECT_EQ(shufa("bench classify --input photo").exit_code, 2);
}

}  // namespace
