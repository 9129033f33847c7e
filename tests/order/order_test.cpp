// Stroke order: the ranking, the reading rule, the model file, and the shipped model's
// held-out order of well-known characters against the corpus order.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <random>

#include "core/resources.hpp"
#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "eval/eval.hpp"
#include "eval/order_data.hpp"
#include "order/order.hpp"

namespace shufa::order {
namespace {

const corpus::Corpus& sharedCorpus() {
  static const corpus::Corpus instance(corpus::defaultSources());
  return instance;
}

const StrokeOrderModel& shippedModel() {
  static const StrokeOrderModel model = StrokeOrderModel::load(defaultModelPath());
  return model;
}

StrokeShape rectStroke(cv::Rect r, bool vertical) {
  StrokeShape shape{cv::Mat::zeros(160, 160, CV_8U), {}};
  cv::rectangle(shape.mask, r, cv::Scalar(255), cv::FILLED);
  const cv::Point2d a =
      vertical ? cv::Point2d(r.x + r.width / 2.0, r.y) : cv::Point2d(r.x, r.y + r.height / 2.0);
  const cv::Point2d b =
      vertical ? cv::Point2d(a.x, r.y + r.height - 1) : cv::Point2d(r.x + r.width - 1, a.y);
  shape.skeleton = {a, (a + b) / 2, b};
  return shape;
}

Exemplar barsExemplar(const std::string& character, int fold, const std::vector<int>& ys) {
  std::vector<StrokeShape> strokes;
  for (int y : ys) strokes.push_back(rectStroke({20, y, 110, 8}, false));
  strokes.push_back(rectStroke({70, 10, 8, 140}, true));  // a 竖 through the bars: the frame
  return exemplarOf(character, fold, strokes);
}

TEST(RankByPrecedence, RecoversAConsistentOrder) {
  std::mt19937 random(3);
  for (int n : {1, 2, 5, 12}) {
    std::vector<int> truth(n);
    std::iota(truth.begin(), truth.end(), 0);
    std::shuffle(truth.begin(), truth.end(), random);
    std::vector<int> position(n);
    for (int p = 0; p < n; ++p) position[truth[p]] = p;
    std::vector<std::vector<double>> precedes(n, std::vector<double>(n, 0.5));
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        if (a != b) precedes[a][b] = position[a] < position[b] ? 0.9 : 0.1;
      }
    }
    EXPECT_EQ(rankByPrecedence(precedes), truth) << n << " strokes";
  }
}

TEST(RankByPrecedence, ConfidentPairsOutweighAWeakContradiction) {
  // 0 before 1 (sure), 1 before 2 (sure), 2 before 0 (barely): 0, 1, 2.
  const std::vector<std::vector<double>> precedes = {
      {0.5, 0.95, 0.45}, {0.05, 0.5, 0.95}, {0.55, 0.05, 0.5}};
  EXPECT_EQ(rankByPrecedence(precedes), (std::vector<int>{0, 1, 2}));
}

TEST(ReadingOrder, RowsTopToBottomThenLeftToRight) {
  // Given out of order: bottom bar, right post, top bar, left post.
  const std::vector<StrokeShape> strokes = {
      rectStroke({20, 130, 120, 10}, false), rectStroke({100, 60, 10, 50}, true),
      rectStroke({20, 20, 120, 10}, false), rectStroke({40, 60, 10, 50}, true)};
  EXPECT_EQ(readingOrder(strokes), (std::vector<int>{2, 3, 1, 0}));
}

TEST(PairFeatures, OneRowPerOrderedPair) {
  const std::vector<StrokeShape> strokes = {rectStroke({20, 75, 120, 10}, false),
                                            rectStroke({75, 20, 10, 120}, true),
                                            rectStroke({20, 140, 120, 8}, false)};
  const auto features = pairFeatures(strokes);
  ASSERT_EQ(features.size(), 3u);
  for (size_t a = 0; a < 3; ++a) {
    for (size_t b = 0; b < 3; ++b) {
      EXPECT_EQ(features[a][b].size(), a == b ? 0u : static_cast<size_t>(kPairFeatureCount));
    }
  }
  // The two bars of a plus cross; the bottom bar crosses nothing. Swapping a pair swaps
  // its first and second stroke's blocks.
  EXPECT_NE(features[0][1], features[1][0]);
  EXPECT_EQ(std::vector<float>(features[0][1].begin(), features[0][1].begin() + 17),
            std::vector<float>(features[1][0].begin() + 17, features[1][0].begin() + 34));
}

TEST(PairFeatures, RefusesMasksOfDifferentSizes) {
  std::vector<StrokeShape> strokes = {rectStroke({20, 75, 120, 10}, false),
                                      rectStroke({75, 20, 10, 120}, true)};
  strokes[1].mask = cv::Mat::zeros(100, 100, CV_8U);
  EXPECT_THROW(pairFeatures(strokes), OrderError);
}

TEST(StrokeOrderModel, MissingOrForeignFilesAreClearErrors) {
  EXPECT_THROW(StrokeOrderModel::load("/nonexistent/model.yml.gz"), OrderError);
  const auto path = std::filesystem::temp_directory_path() / "shufa_wrong_model.yml";
  {
    std::ofstream out(path);
    out << "%YAML:1.0\n---\nfolds: 5\nfeatures: 3\n";
  }
  try {
    StrokeOrderModel::load(path);
    ADD_FAILURE() << "a model for 3 features was accepted";
  } catch (const OrderError& error) {
    EXPECT_NE(std::string(error.what()).find("features"), std::string::npos) << error.what();
  }
  std::filesystem::remove(path);
}

TEST(StrokeOrderModel, TrainsSavesAndLoadsTheSameModel) {
  // Bars stacked top to bottom, written top first: a rule a model must pick up.
  std::vector<OrderExample> examples;
  std::mt19937 random(11);
  for (int i = 0; i < 60; ++i) {
    OrderExample example{"synthetic" + std::to_string(i), {}};
    const int bars = 2 + i % 3;
    for (int b = 0; b < bars; ++b) {
      const int y = 15 + b * (120 / bars) + static_cast<int>(random() % 8);
      example.strokes.push_back(
          rectStroke({20 + static_cast<int>(random() % 10), y, 110, 8}, false));
    }
    examples.push_back(std::move(example));
  }
  const StrokeOrderModel model = StrokeOrderModel::train(examples, {2, 20, 2});
  const auto path = std::filesystem::temp_directory_path() / "shufa_order_model.yml.gz";
  model.save(path);
  const StrokeOrderModel loaded = StrokeOrderModel::load(path);
  std::filesystem::remove(path);
  ASSERT_EQ(loaded.folds(), 2);
  const std::vector<StrokeShape> test = {rectStroke({20, 120, 110, 8}, false),
                                         rectStroke({20, 20, 110, 8}, false),
                                         rectStroke({20, 70, 110, 8}, false)};
  EXPECT_EQ(model.order(test), (std::vector<int>{1, 2, 0}));
  const auto before = model.precedence(test), after = loaded.precedence(test);
  for (size_t a = 0; a < 3; ++a) {
    for (size_t b = 0; b < 3; ++b) EXPECT_NEAR(before[a][b], after[a][b], 1e-6);
  }
  EXPECT_THROW(model.precedence(test, 2), OrderError);
  // Training keeps each character once as an exemplar; the file keeps them to 1e-4.
  ASSERT_EQ(loaded.exemplars().size(), examples.size());
  for (size_t i = 0; i < examples.size(); ++i) {
    const Exemplar &saved = model.exemplars()[i], &read = loaded.exemplars()[i];
    EXPECT_EQ(read.fold, core::foldOf(examples[i].character, 2));
    ASSERT_EQ(read.strokes.size(), saved.strokes.size());
    for (size_t k = 0; k < saved.strokes.size(); ++k) {
      EXPECT_LT(cv::norm(read.strokes[k].start - saved.strokes[k].start), 1e-4);
      EXPECT_LT(cv::norm(read.strokes[k].centroid - saved.strokes[k].centroid), 1e-4);
      EXPECT_LT(cv::norm(read.strokes[k].box.tl() - saved.strokes[k].box.tl()), 1e-4);
      EXPECT_LT(cv::norm(read.strokes[k].box.br() - saved.strokes[k].box.br()), 1e-4);
      EXPECT_GT(saved.strokes[k].box.area(), 0);
      EXPECT_EQ(read.strokes[k].ink_piece, saved.strokes[k].ink_piece);
      EXPECT_GE(saved.strokes[k].ink_piece, 1);  // the bars lie apart: each its own piece
    }
  }
}

TEST(StrokeOrderModel, ExemplarsMustBelongToOneOfItsFolds) {
  std::vector<OrderExample> examples;
  for (int i = 0; i < 20; ++i) {
    examples.push_back(
        {"pair" + std::to_string(i),
         {rectStroke({20, 20, 110, 8}, false), rectStroke({20, 100, 110, 8}, false)}});
  }
  StrokeOrderModel model = StrokeOrderModel::train(examples, {2, 5, 2});
  EXPECT_THROW(model.setExemplars({barsExemplar("x", 2, {20})}), OrderError);
  model.setExemplars({barsExemplar("x", 1, {20})});
  EXPECT_EQ(model.exemplars().size(), 1u);
}

TEST(StrokeOrderModel, FoldsTrainedTogetherLearnTheSameRule) {
  std::vector<OrderExample> examples;
  std::mt19937 random(5);
  for (int i = 0; i < 60; ++i) {
    OrderExample example{"parallel" + std::to_string(i), {}};
    for (int b = 0; b < 3; ++b) {
      const int y = 15 + b * 40 + static_cast<int>(random() % 8);
      example.strokes.push_back(rectStroke({20, y, 110, 8}, false));
    }
    examples.push_back(std::move(example));
  }
  OrderTrainParams params{3, 20, 2};
  params.threads = 2;
  const StrokeOrderModel model = StrokeOrderModel::train(examples, params);
  ASSERT_EQ(model.folds(), 3);
  const std::vector<StrokeShape> test = {rectStroke({20, 100, 110, 8}, false),
                                         rectStroke({20, 20, 110, 8}, false),
                                         rectStroke({20, 60, 110, 8}, false)};
  for (int fold = 0; fold < 3; ++fold) {
    EXPECT_EQ(model.order(test, fold), (std::vector<int>{1, 2, 0})) << "fold " << fold;
    // A rule learnt this clearly is near certain: the trees' summed votes, not one
    // model's yes or no (which would cap it at 1 / (1 + e^-1) = 0.73).
    const auto precedes = model.precedence(test, fold);
    EXPECT_GT(precedes[1][0], 0.9) << "fold " << fold;
    EXPECT_NEAR(precedes[1][0] + precedes[0][1], 1.0, 1e-9);
  }
}

// Training examples from the decomposition: only exact decompositions, strokes in corpus
// order (十: the 横 first, then the 竖), both renderings under the character's name.
TEST(DecomposedOrderExamples, ExactDecompositionsInCorpusOrder) {
  const std::vector<std::string> top = sharedCorpus().topCharacters(150);
  ASSERT_NE(std::find(top.begin(), top.end(), "十"), top.end());
  const auto examples = eval::decomposedOrderExamples(sharedCorpus(), 150, 160, 2);
  EXPECT_GT(examples.size(), 150u);  // most of the 300 renderings decompose exactly
  EXPECT_LT(examples.size(), 300u);  // and not all
  int cross = 0;
  for (const auto& example : examples) {
    ASSERT_NE(std::find(top.begin(), top.end(), example.character), top.end());
    const auto truth = sharedCorpus().render(example.character, 160);
    ASSERT_EQ(example.strokes.size(), truth.stroke_masks.size()) << example.character;
    if (example.character != "十") continue;
    ++cross;
    const cv::Rect first = cv::boundingRect(example.strokes[0].mask);
    const cv::Rect second = cv::boundingRect(example.strokes[1].mask);
    EXPECT_GT(first.width, 3 * first.height);
    EXPECT_GT(second.height, 3 * second.width);
  }
  EXPECT_EQ(cross, 2);
}

// Recall: an exemplar that shares the query's strokes in the same places votes for its own
// order, and the fold or the character left out say nothing.
TEST(Recall, SharedStrokesVoteForTheExemplarsOrder) {
  // The exemplar writes its bars bottom first, against the usual rule.
  const Exemplar exemplar = barsExemplar("bars", 1, {120, 70, 20});
  const Exemplar query = barsExemplar("", 0, {20, 70, 120});  // the same strokes, other order
  const PairRecall recall = recallPairs(query, ExemplarIndex({exemplar}), 2);
  const auto evidence = recallEvidence(recall, -1);
  // Query strokes 0, 1, 2 are the exemplar's 2, 1, 0; stroke 3 (the 竖) is its last.
  EXPECT_GT(evidence[2][1], 0);
  EXPECT_GT(evidence[1][0], 0);
  EXPECT_GT(evidence[2][0], 0);
  for (int bar = 0; bar < 3; ++bar) EXPECT_GT(evidence[bar][3], 0) << bar;
  for (size_t a = 0; a < 4; ++a) {
    for (size_t b = 0; b < 4; ++b) {
      EXPECT_DOUBLE_EQ(evidence[a][b], -evidence[b][a]);
      EXPECT_LE(std::abs(evidence[a][b]), 1.0);
    }
  }
  for (const auto& silent :
       {recallEvidence(recall, 1),
        recallEvidence(recallPairs(query, ExemplarIndex({exemplar}), 2, "bars"), -1)}) {
    for (const auto& row : silent) {
      for (double value : row) EXPECT_EQ(value, 0);
    }
  }
  EXPECT_THROW(recallPairs(query, ExemplarIndex({exemplar}), 1),
               OrderError);  // fold 1 of a 1-fold model
}

TEST(Recall, MoreSharedStrokesWeighMoreAndDistantStrokesNothing) {
  const Exemplar four = barsExemplar("four", 0, {20, 70, 120});
  Exemplar two = four;
  two.strokes.resize(2);
  const Exemplar query = barsExemplar("", 0, {20, 70, 120});
  const double from_four = recallEvidence(recallPairs(query, ExemplarIndex({four}), 1), -1)[0][1];
  const double from_two = recallEvidence(recallPairs(query, ExemplarIndex({two}), 1), -1)[0][1];
  EXPECT_GT(from_two, 0);
  EXPECT_GT(from_four, from_two);
  // The bars moved down by a fifth of the character: nothing in the same place.
  const Exemplar moved = barsExemplar("moved", 0, {50, 100, 150});
  Exemplar far = moved;
  far.strokes.pop_back();  // the 竖 would still match
  EXPECT_EQ(recallEvidence(recallPairs(query, ExemplarIndex({far}), 1), -1)[0][1], 0);
}

// A part is known wherever it stands: three bars written bottom first beside a 竖 teach
// the order of the same three bars on the other side of another 竖.
TEST(Recall, APartIsRecalledInAnotherPlace) {
  auto character = [](int bars_x, int stick_x, const std::vector<int>& ys, bool stick_first) {
    std::vector<StrokeShape> strokes;
    if (stick_first) strokes.push_back(rectStroke({stick_x, 10, 8, 140}, true));
    for (int y : ys) strokes.push_back(rectStroke({bars_x, y, 50, 8}, false));
    if (!stick_first) strokes.push_back(rectStroke({stick_x, 10, 8, 140}, true));
    return strokes;
  };
  const Exemplar exemplar = exemplarOf("left bars", 0, character(10, 100, {120, 70, 20}, false));
  const Exemplar query = exemplarOf("", 0, character(90, 10, {30, 80, 130}, true));
  const ExemplarIndex index({exemplar});
  EXPECT_FALSE(index.partsOf(3).empty());
  const auto evidence = recallEvidence(recallPairs(query, index, 1), -1);
  // Query: 0 the 竖, then the bars top (1), middle (2), bottom (3).
  EXPECT_GT(evidence[3][2], 0);
  EXPECT_GT(evidence[2][1], 0);
  EXPECT_GT(evidence[3][1], 0);
  EXPECT_EQ(evidence[0][1], 0);  // the 竖 stands elsewhere: nothing known about it
}

// A connected piece of ink is a part even where no straight cut frees it: the three strokes
// of a 土 inside an L-shaped stroke that wraps it (whose box covers it, so the XY cut keeps
// them together, and whose frame moves the 土 off the exemplar's places) are known from a 土
// written alone, bottom bar first. Without the pieces (a model file from before they were
// stored) nothing is recalled.
TEST(Recall, AConnectedPieceIsRecalledWhereNoCutFreesIt) {
  auto tu = [](int left, int top, int size) {
    const int bar = size / 12;
    return std::vector<StrokeShape>{
        rectStroke({left, top + size - bar, size, bar}, false),                    // bottom bar
        rectStroke({left + size / 2 - bar / 2, top, bar, size}, true),             // the 竖
        rectStroke({left + size / 6, top + size / 3, size * 2 / 3, bar}, false)};  // upper
  };
  const Exemplar exemplar = exemplarOf("tu", 0, tu(40, 40, 80));
  std::vector<StrokeShape> query = tu(30, 20, 96);
  StrokeShape wrap{cv::Mat::zeros(160, 160, CV_8U), {}};
  cv::rectangle(wrap.mask, cv::Rect(5, 10, 8, 142), cv::Scalar(255), cv::FILLED);
  cv::rectangle(wrap.mask, cv::Rect(5, 145, 150, 8), cv::Scalar(255), cv::FILLED);
  wrap.skeleton = {{9, 10}, {9, 149}, {154, 149}};
  query.push_back(wrap);
  const Exemplar query_exemplar = exemplarOf("", 0, query);
  ASSERT_EQ(query_exemplar.strokes[0].ink_piece, query_exemplar.strokes[2].ink_piece);
  ASSERT_NE(query_exemplar.strokes[0].ink_piece, query_exemplar.strokes[3].ink_piece);
  std::vector<cv::Rect2d> boxes;
  for (const auto& stroke : query_exemplar.strokes) boxes.push_back(stroke.box);
  EXPECT_TRUE(cutParts(boxes).empty());

  const auto evidence =
      recallEvidence(recallPairs(query_exemplar, ExemplarIndex({exemplar}), 1), -1);
  EXPECT_GT(evidence[0][1], 0);  // the exemplar's order: bottom bar, 竖, upper bar
  EXPECT_GT(evidence[1][2], 0);
  EXPECT_GT(evidence[0][2], 0);
  EXPECT_EQ(evidence[0][3], 0);  // the wrap is nowhere in the exemplar

  Exemplar unknown_pieces = query_exemplar, old_exemplar = exemplar;
  for (auto& stroke : unknown_pieces.strokes) stroke.ink_piece = -1;
  for (auto& stroke : old_exemplar.strokes) stroke.ink_piece = -1;
  const auto without =
      recallEvidence(recallPairs(unknown_pieces, ExemplarIndex({old_exemplar}), 1), -1);
  EXPECT_EQ(without[0][1], 0);
  EXPECT_EQ(without[1][2], 0);
}

// The plain trees predict what cv::ml predicts, to the last bit: the YAML model's
// precedence both ways, over the true strokes of the top 300 (every fold and all folds).
// Then the binary form written from it predicts the same, and knows it has no cv::ml form.
TEST(StrokeOrderModel, PlainTreesAndTheBinaryFormPredictWhatOpenCvPredicts) {
  const auto yaml =
      StrokeOrderModel::load(core::resourcePath(nullptr, "assets/models/stroke-order.yml.gz"));
  const auto path = std::filesystem::temp_directory_path() / "shufa_order_model_test.bin";
  yaml.save(path);
  const StrokeOrderModel binary = StrokeOrderModel::load(path);
  std::filesystem::remove(path);
  ASSERT_EQ(binary.folds(), yaml.folds());
  ASSERT_EQ(binary.exemplars().size(), yaml.exemplars().size());
  const auto examples = eval::orderExamples(sharedCorpus(), 300, 160, 2);
  ASSERT_GT(examples.size(), 250u);
  size_t pairs = 0;
  for (const auto& example : examples) {
    for (int fold : {-1, core::foldOf(example.character, yaml.folds())}) {
      const auto reference = yaml.precedenceByOpenCv(example.strokes, fold);
      ASSERT_EQ(yaml.precedence(example.strokes, fold), reference) << example.character;
      ASSERT_EQ(binary.precedence(example.strokes, fold), reference) << example.character;
      pairs += reference.size() * reference.size();
    }
  }
  EXPECT_GT(pairs, 10000u);
  EXPECT_THROW(binary.precedenceByOpenCv(examples.front().strokes), OrderError);
  EXPECT_THROW(binary.save(std::filesystem::temp_directory_path() / "shufa_order.yml"), OrderError);
}

// A binary model cut short, or with a tree that points back at its own root, is refused
// with the file's name, not read past its end or walked forever.
TEST(StrokeOrderModel, DamagedBinaryFilesAreClearErrors) {
  const auto whole = std::filesystem::temp_directory_path() / "shufa_order_whole.bin";
  shippedModel().save(whole);
  std::ifstream in(whole, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  std::filesystem::remove(whole);
  const auto damaged = std::filesystem::temp_directory_path() / "shufa_order_damaged.bin";
  auto expectRefused = [&](const std::string& content, const std::string& why) {
    std::ofstream(damaged, std::ios::binary) << content;
    try {
      StrokeOrderModel::load(damaged);
      ADD_FAILURE() << why << " was accepted";
    } catch (const OrderError& error) {
      EXPECT_NE(std::string(error.what()).find(damaged.string()), std::string::npos)
          << error.what();
    }
  };
  for (size_t keep : {size_t{30}, bytes.size() / 3, bytes.size() - 1})
    expectRefused(bytes.substr(0, keep), "a file cut at " + std::to_string(keep));
  expectRefused(bytes + "x", "a byte after the end");
  // The first node of the first fold: magic (8 + 18), mark, version, features, folds, count.
  const size_t first_node = 8 + 18 + 4 + 4 + 4 + 4 + 8;
  std::string looping = bytes;
  const int32_t back_to_root = 0;
  std::memcpy(looping.data() + first_node + 8, &back_to_root, sizeof back_to_root);
  expectRefused(looping, "a node whose left child is itself");
  std::filesystem::remove(damaged);
}

// The shipped model knows the characters it was trained on: with every fold's exemplars
// (as served), their true strokes come out in corpus order, given in a shuffle.
TEST(StrokeOrderModel, ShippedModelWritesTheCharactersItKnowsInCorpusOrder) {
  ASSERT_GT(shippedModel().exemplars().size(), 3000u);
  const auto examples = eval::orderExamples(sharedCorpus(), 300, 160, 2);
  std::mt19937 random(3);
  int exact = 0;
  for (const auto& example : examples) {
    std::vector<int> shuffled(example.strokes.size());
    std::iota(shuffled.begin(), shuffled.end(), 0);
    std::shuffle(shuffled.begin(), shuffled.end(), random);
    std::vector<StrokeShape> presented;
    for (int index : shuffled) presented.push_back(example.strokes[index]);
    const std::vector<int> order = shippedModel().order(presented);
    bool in_order = true;
    for (size_t p = 0; p < order.size(); ++p) in_order &= shuffled[order[p]] == static_cast<int>(p);
    exact += in_order;
    if (!in_order) ADD_FAILURE() << example.character << " out of corpus order";
  }
  EXPECT_EQ(exact, static_cast<int>(examples.size()));
}

class WellKnownCharacter : public ::testing::TestWithParam<const char*> {};

// The corpus order of the ground-truth strokes, predicted by the fold model that never
// saw the character. The strokes are given last first, so that a ranking which keeps
// undecided pairs in input order cannot pass by that.
TEST_P(WellKnownCharacter, HeldOutModelWritesTheCorpusOrder) {
  const std::string character = GetParam();
  auto shapes = eval::truthShapes(sharedCorpus().render(character, 160));
  std::reverse(shapes.begin(), shapes.end());
  const int fold = core::foldOf(character, shippedModel().folds());
  std::vector<int> expected(shapes.size());
  std::iota(expected.rbegin(), expected.rend(), 0);
  EXPECT_EQ(shippedModel().order(shapes, fold), expected);
}

INSTANTIATE_TEST_SUITE_P(Order, WellKnownCharacter,
                         ::testing::Values("永", "十", "口", "国", "火", "小"));

// End to end: decomposed from the rendered outline, then ordered.
TEST(OrderStrokes, DecomposedStrokesComeInWritingOrder) {
  for (const char* character : {"十", "火", "川", "大", "小"}) {
    SCOPED_TRACE(character);
    const corpus::GroundTruth truth = sharedCorpus().render(character, 160);
    decompose::DecompositionResult result = decompose::decompose(truth.outline_image);
    orderStrokes(result, &shippedModel(), core::foldOf(character, shippedModel().folds()));
    std::vector<cv::Mat> masks;
    for (const auto& stroke : result.strokes) masks.push_back(stroke.mask_input);
    const eval::CharacterScore score = eval::scoreCharacter(masks, truth.stroke_masks);
    ASSERT_TRUE(score.exact());
    EXPECT_TRUE(score.order_exact());
  }
}

// Without a model the strokes are sorted by the reading rule: sorting again changes nothing.
TEST(OrderStrokes, WithoutAModelFallsBackToReadingOrder) {
  const corpus::GroundTruth truth = sharedCorpus().render("国", 160);
  decompose::DecompositionResult result = decompose::decompose(truth.outline_image);
  const size_t count = result.strokes.size();
  ASSERT_GT(count, 3u);
  std::reverse(result.strokes.begin(), result.strokes.end());
  orderStrokes(result, nullptr);
  ASSERT_EQ(result.strokes.size(), count);
  std::vector<int> identity(count);
  std::iota(identity.begin(), identity.end(), 0);
  EXPECT_EQ(readingOrder(shapesOf(result)), identity);
}

/// A horizontal bar of the given thickness between two points, with its skeleton.
StrokeShape barShape(cv::Point from, cv::Point to, int thickness_px) {
  StrokeShape shape;
  shape.mask = cv::Mat::zeros(160, 160, CV_8U);
  cv::line(shape.mask, from, to, cv::Scalar(255), thickness_px);
  for (int x = from.x; x <= to.x; ++x) shape.skeleton.emplace_back(x, from.y);
  return shape;
}

TEST(TurnedShapes, TurnsMaskAndSkeletonTogether) {
  const StrokeShape bar = barShape({30, 60}, {130, 60}, 7);
  const double angle_rad = 0.1;
  const StrokeShape turned = turnedShapes({bar}, angle_rad).front();
  const cv::Point2d chord = turned.skeleton.back() - turned.skeleton.front();
  EXPECT_NEAR(std::atan2(chord.y, chord.x), angle_rad, 1e-9);  // x turns towards y
  // The mask went with its skeleton: the turned skeleton's middle lies on turned ink.
  const cv::Point2d middle = turned.skeleton[turned.skeleton.size() / 2];
  EXPECT_GT(turned.mask.at<unsigned char>(cv::Point(middle)), 0);
  EXPECT_NEAR(cv::countNonZero(turned.mask), cv::countNonZero(bar.mask),
              0.05 * cv::countNonZero(bar.mask));
  const StrokeShape back = turnedShapes({turned}, -angle_rad).front();
  EXPECT_GT(eval::maskIoU(back.mask, bar.mask), 0.85);
}

// Two bars side by side, read left to right; a photo turned by -0.3 rad lifts the right
// one into an earlier row of the reading rule, unless the page's turn is undone first.
TEST(OrderStrokes, ATurnedPhotoIsOrderedAsIfTurnedBack) {
  const double page_turn_rad = -0.3;
  const std::vector<StrokeShape> turned = turnedShapes(
      {barShape({20, 80}, {70, 80}, 6), barShape({90, 80}, {140, 80}, 6)}, page_turn_rad);
  decompose::DecompositionResult result;
  for (const StrokeShape& shape : turned) {
    decompose::Stroke stroke;
    stroke.mask_working = shape.mask;
    stroke.skeleton_working = shape.skeleton;
    result.strokes.push_back(stroke);
  }
  decompose::DecompositionResult unturned = result;
  orderStrokes(unturned, nullptr);
  ASSERT_EQ(unturned.strokes.front().skeleton_working.front().x,
            turned[1].skeleton.front().x);  // as photographed, the right bar reads first
  result.page_skew_rad = page_turn_rad;
  orderStrokes(result, nullptr);
  EXPECT_EQ(result.strokes.front().skeleton_working.front().x, turned[0].skeleton.front().x);
}

}  // namespace
}  // namespace shufa::order
