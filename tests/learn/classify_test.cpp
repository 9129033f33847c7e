// The stroke classifier: labels, features, libsvm training, model files, confusion counts.
#include "learn/classify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

namespace shufa::learn {
namespace {

namespace fs = std::filesystem;

std::vector<cv::Point2d> line(cv::Point2d from, cv::Point2d to, int points = 15) {
  std::vector<cv::Point2d> out;
  for (int i = 0; i < points; ++i) out.push_back(from + (to - from) * (i / double(points - 1)));
  return out;
}

// Horizontal, vertical and falling strokes of random length and place, a little noise.
std::vector<LabeledStroke> syntheticStrokes(int per_class, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> place(20, 100), length(30, 60), noise(-1.5, 1.5);
  std::vector<LabeledStroke> strokes;
  for (int i = 0; i < per_class; ++i) {
    const cv::Point2d start(place(random), place(random));
    const double l = length(random);
    const std::vector<std::pair<std::string, cv::Point2d>> kinds = {
        {"横", {l, noise(random)}}, {"竖", {noise(random), l}}, {"撇", {-0.7 * l, 0.7 * l}}};
    for (const auto& [type, delta] : kinds) {
      auto points = line(start, start + delta);
      for (auto& p : points) p += cv::Point2d(noise(random), noise(random));
      strokes.push_back({strokeFeatures(points), type, "c" + std::to_string(i), "test"});
    }
  }
  return strokes;
}

TEST(LearnLabels, WithLabelsKeepsOrRenames) {
  const std::vector<LabeledStroke> strokes = {
      {{0}, "横", "", ""}, {{0}, "提", "", ""}, {{0}, "点2", "", ""}};
  const auto five = withLabels(strokes, LabelSet::kPaper);
  ASSERT_EQ(five.size(), 2u);
  EXPECT_EQ(five[0].type, "horizontal");
  EXPECT_EQ(five[1].type, "point");
  EXPECT_EQ(withLabels(strokes, LabelSet::kFull).size(), 3u);
  EXPECT_THROW(parseLabelSet("seven"), ClassifyError);
}

TEST(LearnFeatures, PointsRelativeToTheFirstOverTheScale) {
  const auto features = strokeFeatures(line({10, 20}, {38, 20}));  // 2 px per step
  ASSERT_EQ(features.size(), 28u);
  for (int i = 0; i < 14; ++i) {
    EXPECT_NEAR(features[2 * i], 2.0 * (i + 1) / 144, 1e-12);
    EXPECT_NEAR(features[2 * i + 1], 0, 1e-12);
  }
}

TEST(LearnFeatures, ResamplesOtherPointCounts) {
  // Two points of a straight stroke give the same features as its fifteen.
  const auto two = strokeFeatures(line({0, 0}, {0, 70}, 2));
  const auto fifteen = strokeFeatures(line({0, 0}, {0, 70}, 15));
  ASSERT_EQ(two.size(), fifteen.size());
  for (size_t i = 0; i < two.size(); ++i) EXPECT_NEAR(two[i], fifteen[i], 1e-9);
  EXPECT_THROW(strokeFeatures(std::vector<cv::Point2d>{}), ClassifyError);
  EXPECT_THROW(strokeFeatures({{0, 0}, {NAN, 1}}), ClassifyError);
}

TEST(LearnClassifier, LearnsDirectionsAndKeepsThemThroughItsFile) {
  const auto train = syntheticStrokes(40, 1);
  const auto test = syntheticStrokes(20, 2);
  const auto model = StrokeClassifier::train(train, SvmParams{8, 8});
  EXPECT_EQ(model.classes(), (std::vector<std::string>{"撇", "横", "竖"}));
  const ConfusionMatrix matrix = evaluate(model, test);
  EXPECT_GE(matrix.accuracy(), 0.98);

  const fs::path path = fs::temp_directory_path() / "shufa-classify-test.model";
  model.save(path.string());
  const auto loaded = StrokeClassifier::load(path.string());
  fs::remove(path);
  EXPECT_EQ(loaded.classes(), model.classes());
  EXPECT_EQ(loaded.labelSet(), LabelSet::kFull);
  for (const auto& s : test) {
    const Prediction a = model.predict(s.features), b = loaded.predict(s.features);
    EXPECT_EQ(a.type, b.type);
    EXPECT_NEAR(a.confidence, b.confidence, 1e-6);
    ASSERT_EQ(a.probabilities.size(), 3u);
    double sum = 0;
    for (const auto& [type, p] : a.probabilities) sum += p;
    EXPECT_NEAR(sum, 1, 1e-6);
    EXPECT_EQ(a.probabilities.front().first, a.type);
  }
}

TEST(LearnClassifier, RefusesWhatItCannotTrainOn) {
  auto strokes = syntheticStrokes(5, 3);
  std::vector<LabeledStroke> one_class;
  for (const auto& s : strokes)
    if (s.type == "横") one_class.push_back(s);
  EXPECT_THROW(StrokeClassifier::train(one_class), ClassifyError);
  strokes[1].features.pop_back();
  EXPECT_THROW(StrokeClassifier::train(strokes), ClassifyError);
}

TEST(LearnClassifier, BadModelFilesNameTheFile) {
  const fs::path path = fs::temp_directory_path() / "shufa-bad.model";
  for (const std::string text : {"", "not a model\n", "shufa-stroke-classifier 1\nlabel_set full\n",
                                 "shufa-stroke-classifier 1\nlabel_set full\nfeatures 15 144\n"
                                 "classes 2\na\nb\nlibsvm\ngarbage\n"}) {
    std::ofstream(path) << text;
    try {
      StrokeClassifier::load(path.string());
      ADD_FAILURE() << "loaded: " << text;
    } catch (const ClassifyError& error) {
      EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
    }
  }
  fs::remove(path);
  EXPECT_THROW(StrokeClassifier::load("/no/such/model"), ClassifyError);
}

TEST(LearnClassifier, CutOrCorruptModelFilesAreRefusedNotRead) {
  const auto model = StrokeClassifier::train(syntheticStrokes(10, 5), SvmParams{8, 8});
  const fs::path path = fs::temp_directory_path() / "shufa-cut.model";
  model.save(path.string());
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // Cut anywhere: every prefix is refused with the file's name, none crashes.
  for (double share : {0.05, 0.2, 0.5, 0.8, 0.95, 0.999}) {
    std::ofstream(path) << text.substr(0, static_cast<size_t>(text.size() * share));
    EXPECT_THROW(StrokeClassifier::load(path.string()), ClassifyError) << share;
  }
  auto corrupted = [&](const std::string& from, const std::string& to) {
    std::string changed = text;
    const auto at = changed.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    changed.replace(at, from.size(), to);
    std::ofstream(path) << changed;
    EXPECT_THROW(StrokeClassifier::load(path.string()), ClassifyError) << to;
  };
  corrupted("labels ", "labels 7 ");       // a label beyond the classes
  corrupted("nsv ", "nsv 1000 ");          // counts that do not add up
  corrupted("features 15", "features 1");  // too few points
  corrupted("label_set full", "label_set seven");
  fs::remove(path);
}

// The binary form holds the same model as the text form: the same classes and features,
// predictions equal to the bit, by both predictors. A cut or padded binary file is refused.
TEST(LearnClassifier, TheBinaryFormReadsBackTheSameModel) {
  const auto model = StrokeClassifier::train(syntheticStrokes(30, 7), SvmParams{8, 8});
  const fs::path text = fs::temp_directory_path() / "shufa-form.model";
  const fs::path binary = fs::temp_directory_path() / "shufa-form.bin";
  model.save(text.string());
  StrokeClassifier::load(text.string()).save(binary.string());
  const auto from_text = StrokeClassifier::load(text.string());
  const auto from_binary = StrokeClassifier::load(binary.string());
  EXPECT_EQ(from_binary.classes(), model.classes());
  EXPECT_EQ(from_binary.labelSet(), model.labelSet());
  EXPECT_EQ(from_binary.featureParams().points, model.featureParams().points);
  EXPECT_EQ(from_binary.supportVectors(), model.supportVectors());
  for (const auto& s : syntheticStrokes(15, 8)) {
    const Prediction a = from_text.predict(s.features), b = from_binary.predict(s.features);
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.probabilities, b.probabilities);
    EXPECT_EQ(from_text.predictByLibsvm(s.features).probabilities,
              from_binary.predictByLibsvm(s.features).probabilities);
  }
  std::string bytes;
  {
    std::ifstream in(binary, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  for (size_t keep : {size_t{20}, bytes.size() / 2, bytes.size() - 1}) {
    std::ofstream(binary, std::ios::binary) << bytes.substr(0, keep);
    EXPECT_THROW(StrokeClassifier::load(binary.string()), ClassifyError) << keep;
  }
  std::ofstream(binary, std::ios::binary) << bytes << "x";
  try {
    StrokeClassifier::load(binary.string());
    ADD_FAILURE() << "a byte after the end was accepted";
  } catch (const ClassifyError& error) {
    EXPECT_NE(std::string(error.what()).find(binary.string()), std::string::npos) << error.what();
  }
  fs::remove(text);
  fs::remove(binary);
}

// The build ships both forms of the default classifier; they predict alike.
TEST(LearnClassifier, TheShippedFormsAgree) {
  const std::string binary = defaultClassifierPath();
  ASSERT_EQ(fs::path(binary).extension(), ".bin") << binary;
  const std::string text = (fs::path(binary).parent_path() / "stroke-classifier.model").string();
  const auto a = StrokeClassifier::load(text), b = StrokeClassifier::load(binary);
  ASSERT_EQ(a.classes(), b.classes());
  for (const auto& s : syntheticStrokes(10, 9))
    EXPECT_EQ(a.predict(s.features).probabilities, b.predict(s.features).probabilities);
}

TEST(LearnConfusion, CountsAccuracyAndRecall) {
  ConfusionMatrix m;
  m.add("a", "a");
  m.add("a", "b");
  m.add("b", "b");
  m.add("b", "b");
  EXPECT_EQ(m.total(), 4);
  EXPECT_DOUBLE_EQ(m.accuracy(), 0.75);
  EXPECT_DOUBLE_EQ(*m.recall("a"), 0.5);
  EXPECT_DOUBLE_EQ(*m.recall("b"), 1.0);
  EXPECT_FALSE(m.recall("c").has_value());
  EXPECT_EQ(m.counts[0][1], 1);  // truth a, predicted b
}

TEST(LearnGridSearch, BestIsTheMostAccuratePointOfTheGrid) {
  const auto strokes = syntheticStrokes(15, 4);
  GridSearchParams params;
  params.log2_c = {-1, 3};
  params.log2_gamma = {-9, 3};
  params.folds = 3;
  params.threads = 2;
  const auto result = gridSearch(strokes, params);
  ASSERT_EQ(result.grid.size(), 4u);
  double best = 0;
  for (const auto& p : result.grid) {
    EXPECT_GE(p.accuracy, 0);
    EXPECT_LE(p.accuracy, 1);
    best = std::max(best, p.accuracy);
  }
  EXPECT_DOUBLE_EQ(result.best.accuracy, best);
  EXPECT_GE(best, 0.95);
  EXPECT_DOUBLE_EQ(result.grid[0].c, 0.5);
  EXPECT_DOUBLE_EQ(result.grid[0].gamma, 1.0 / 512);
  EXPECT_DOUBLE_EQ(result.grid[3].c, 8);
  EXPECT_DOUBLE_EQ(result.grid[3].gamma, 8);
}

}  // namespace
}  // namespace shufa::learn
