// readPage: the one reading of an image that the server, the CLI and the benchmarks share.
#include <gtest/gtest.h>

#include "corpus/corpus.hpp"
#include "pipeline/read_page.hpp"
#include "pipeline/result_json.hpp"

namespace shufa::pipeline {
namespace {

TEST(ReadPage, OrdersAndNamesEveryStrokeAsTheStepsDoOneByOne) {
  const corpus::Corpus corpus(corpus::defaultSources());
  const cv::Mat image = corpus.render("永", 200).outline_image;
  const auto order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
  const PageReading reading = readPage(image, {}, {&order_model, &classifier});
  // The oracle: the steps called one by one.
  decompose::PageDecomposition steps = decompose::decomposePage(image);
  ASSERT_EQ(reading.page.characters.size(), steps.characters.size());
  ASSERT_EQ(reading.predictions.size(), steps.characters.size());
  for (size_t c = 0; c < steps.characters.size(); ++c) {
    order::orderStrokes(steps.characters[c], &order_model);
    const auto predictions = learn::classifyStrokes(steps.characters[c], classifier);
    const auto& strokes = reading.page.characters[c].strokes;
    ASSERT_EQ(strokes.size(), steps.characters[c].strokes.size());
    ASSERT_EQ(reading.predictions[c].size(), strokes.size());
    for (size_t s = 0; s < strokes.size(); ++s) {
      EXPECT_EQ(strokes[s].points_input, steps.characters[c].strokes[s].points_input) << s;
      EXPECT_EQ(reading.predictions[c][s].type, predictions[s].type) << s;
    }
  }
  EXPECT_EQ(reading.page.characters[0].strokes.size(), 5u);
}

TEST(ReadPage, WithoutAClassifierNamesNothingAndStopsAtItsDeadline) {
  const corpus::Corpus corpus(corpus::defaultSources());
  const cv::Mat image = corpus.render("十", 200).outline_image;
  EXPECT_TRUE(readPage(image, {}, {}).predictions.empty());
  decompose::DecomposeParams late;
  late.deadline = std::chrono::steady_clock::now();
  EXPECT_THROW(readPage(image, late, {}), decompose::DecomposeError);
}

TEST(StoredReading, GivesBackTheBoxesAndTheFirstCharactersFeatures) {
  const corpus::Corpus corpus(corpus::defaultSources());
  cv::Mat page(200, 420, CV_8UC1, cv::Scalar(255));
  corpus.render("十", 180).outline_image.copyTo(page(cv::Rect(10, 10, 180, 180)));
  corpus.render("人", 180).outline_image.copyTo(page(cv::Rect(230, 10, 180, 180)));
  const auto classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
  const PageReading reading = readPage(page, {}, {nullptr, &classifier});
  const auto stored = storedReadingOf(encodeReading(page, reading, {}, "m").document);
  EXPECT_EQ(stored.input_px, page.size());
  ASSERT_EQ(stored.boxes_px.size(), 2u);
  for (size_t c = 0; c < 2; ++c) EXPECT_EQ(stored.boxes_px[c], cv::Rect2d(reading.page.boxes[c]));
  EXPECT_LT(stored.boxes_px[0].x, stored.boxes_px[1].x);
  const auto& first = reading.page.characters[0].strokes;
  ASSERT_EQ(stored.features_by_stroke.size(), first.size());
  for (size_t s = 0; s < first.size(); ++s)
    EXPECT_EQ(stored.features_by_stroke.at(static_cast<int>(s)), learn::strokeFeatures(first[s]));
  EXPECT_TRUE(storedReadingOf(nlohmann::json::object()).boxes_px.empty());
  EXPECT_THROW(storedReadingOf(nlohmann::json::parse(R"({"characters": [{"box": [1]}]})")),
               decompose::DecomposeError);
}

}  // namespace
}  // namespace shufa::pipeline
