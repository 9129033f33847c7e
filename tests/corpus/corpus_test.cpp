// Corpus against the installed ground truth (node_modules, the generated type table, gkai00mp).
#include <gtest/gtest.h>

#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "corpus/corpus.hpp"

namespace shufa::corpus {
namespace {

constexpr int kSizePx = 160;

// Loading reads ~10k frequency rows and the type table: share one instance per suite.
class CorpusTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { corpus_ = new Corpus(defaultSources()); }
  static void TearDownTestSuite() {
    delete corpus_;
    corpus_ = nullptr;
  }
  static const Corpus& corpus() { return *corpus_; }

 private:
  static inline const Corpus* corpus_ = nullptr;
};

cv::Mat inkOf(const cv::Mat& image) { return image == 0; }

double inkIoU(const cv::Mat& a, const cv::Mat& b) {
  const double intersection = cv::countNonZero(inkOf(a) & inkOf(b));
  const double union_count = cv::countNonZero(inkOf(a) | inkOf(b));
  return union_count == 0 ? 0 : intersection / union_count;
}

TEST_F(CorpusTest, TopCharactersInJunDaOrder) {
  EXPECT_EQ(corpus().topCharacters(5), (std::vector<std::string>{"的", "一", "是", "不", "了"}));
  EXPECT_TRUE(corpus().topCharacters(0).empty());
  EXPECT_EQ(corpus().topCharacters(3500).size(), 3500u);
  EXPECT_EQ(corpus().rank("的"), 1);
  EXPECT_EQ(corpus().rank("了"), 5);
  EXPECT_EQ(corpus().rank("a"), 0);
}

TEST_F(CorpusTest, RecordOfYong) {
  const CharacterRecord record = corpus().record("永");
  EXPECT_EQ(record.character, "永");
  EXPECT_GT(record.rank, 0);
  ASSERT_EQ(record.stroke_paths.size(), 5u);
  ASSERT_EQ(record.medians.size(), 5u);
  EXPECT_EQ(record.type_names, (std::vector<std::string>{"点", "横折钩", "横撇|横钩", "撇", "捺"}));
  for (const auto& median : record.medians) EXPECT_GE(median.size(), 2u);
}

TEST_F(CorpusTest, RecordOfUnknownCharacterThrows) {
  EXPECT_THROW(corpus().record("a"), CorpusError);
  EXPECT_THROW(corpus().record("十一"), CorpusError);
  EXPECT_THROW(corpus().record(""), CorpusError);
  EXPECT_THROW(corpus().render("十", 0), CorpusError);
}

TEST_F(CorpusTest, RenderShi) {
  const GroundTruth truth = corpus().render("十", kSizePx);
  EXPECT_EQ(truth.character, "十");
  ASSERT_EQ(truth.outline_image.type(), CV_8U);
  ASSERT_EQ(truth.outline_image.size(), cv::Size(kSizePx, kSizePx));
  ASSERT_EQ(truth.stroke_masks.size(), 2u);
  ASSERT_EQ(truth.medians.size(), 2u);
  EXPECT_EQ(truth.type_names, (std::vector<std::string>{"横", "竖"}));

  cv::Mat mask_union(kSizePx, kSizePx, CV_8U, cv::Scalar(0));
  for (const cv::Mat& mask : truth.stroke_masks) {
    ASSERT_EQ(mask.type(), CV_8U);
    ASSERT_EQ(mask.size(), cv::Size(kSizePx, kSizePx));
    EXPECT_GT(cv::countNonZero(mask), 200);
    EXPECT_EQ(cv::countNonZero((mask != 0) & (mask != 255)), 0);  // Binary.
    mask_union |= mask;
  }
  EXPECT_EQ(cv::countNonZero((truth.outline_image != 0) & (truth.outline_image != 255)), 0);
  EXPECT_EQ(cv::countNonZero(mask_union != inkOf(truth.outline_image)), 0);
  // The horizontal stroke is wide and flat, the vertical one tall and thin.
  const cv::Rect horizontal = cv::boundingRect(truth.stroke_masks[0]);
  const cv::Rect vertical = cv::boundingRect(truth.stroke_masks[1]);
  EXPECT_GT(horizontal.width, 3 * horizontal.height);
  EXPECT_GT(vertical.height, 3 * vertical.width);
  // They cross: both contain the crossing point.
  const cv::Point crossing(vertical.x + vertical.width / 2, horizontal.y + horizontal.height / 2);
  EXPECT_EQ(truth.stroke_masks[0].at<unsigned char>(crossing), 255);
  EXPECT_EQ(truth.stroke_masks[1].at<unsigned char>(crossing), 255);
}

TEST_F(CorpusTest, MediansInFrameAndOnTheirStrokes) {
  for (const std::string& character : corpus().topCharacters(50)) {
    const GroundTruth truth = corpus().render(character, kSizePx);
    ASSERT_EQ(truth.medians.size(), truth.stroke_masks.size()) << character;
    for (std::size_t stroke = 0; stroke < truth.medians.size(); ++stroke) {
      const auto& median = truth.medians[stroke];
      ASSERT_GE(median.size(), 2u) << character;
      int on_stroke = 0;
      for (const cv::Point2d& point : median) {
        EXPECT_GE(point.x, 0) << character;
        EXPECT_LE(point.x, kSizePx) << character;
        EXPECT_GE(point.y, 0) << character;
        EXPECT_LE(point.y, kSizePx) << character;
        const cv::Point pixel(std::clamp(static_cast<int>(point.x), 0, kSizePx - 1),
                              std::clamp(static_cast<int>(point.y), 0, kSizePx - 1));
        on_stroke += truth.stroke_masks[stroke].at<unsigned char>(pixel) != 0;
      }
      // Medians run inside their own stroke (their ends may poke just past it).
      EXPECT_GE(on_stroke, static_cast<int>(median.size()) / 2) << character << " " << stroke;
    }
  }
}

TEST_F(CorpusTest, FontGlyphLinesUpWithOutlines) {
  for (const std::string character : {"十", "永", "的", "我", "爱", "书", "国", "龙"}) {
    const GroundTruth truth = corpus().render(character, kSizePx);
    ASSERT_FALSE(truth.font_image.empty()) << character;
    ASSERT_EQ(truth.font_image.type(), CV_8U);
    ASSERT_EQ(truth.font_image.size(), cv::Size(kSizePx, kSizePx));
    EXPECT_EQ(cv::countNonZero((truth.font_image != 0) & (truth.font_image != 255)), 0);
    EXPECT_GT(inkIoU(truth.font_image, truth.outline_image), 0.85) << character;
  }
}

TEST_F(CorpusTest, RendersOtherSizes) {
  const GroundTruth small = corpus().render("永", 64);
  EXPECT_EQ(small.outline_image.size(), cv::Size(64, 64));
  EXPECT_EQ(small.font_image.size(), cv::Size(64, 64));
  EXPECT_EQ(small.stroke_masks.size(), 5u);
  const GroundTruth large = corpus().render("永", 512);
  // Ink area scales with the square of the size.
  const double ratio = static_cast<double>(cv::countNonZero(inkOf(large.outline_image))) /
                       cv::countNonZero(inkOf(small.outline_image));
  EXPECT_NEAR(ratio, 64.0, 6.0);
}

TEST_F(CorpusTest, ConcurrentRendersMatchSequential) {
  const std::vector<std::string> characters = corpus().topCharacters(40);
  std::vector<GroundTruth> sequential;
  for (const std::string& character : characters) sequential.push_back(corpus().render(character));
  std::vector<GroundTruth> concurrent(characters.size());
  std::vector<std::thread> workers;
  constexpr int kThreads = 4;
  for (int worker = 0; worker < kThreads; ++worker) {
    workers.emplace_back([&, worker] {
      for (std::size_t i = worker; i < characters.size(); i += kThreads) {
        concurrent[i] = corpus().render(characters[i]);
      }
    });
  }
  for (std::thread& thread : workers) thread.join();
  for (std::size_t i = 0; i < characters.size(); ++i) {
    EXPECT_EQ(cv::countNonZero(sequential[i].outline_image != concurrent[i].outline_image), 0);
    EXPECT_EQ(cv::countNonZero(sequential[i].font_image != concurrent[i].font_image), 0);
  }
}

TEST(CorpusSourcesTest, MissingDirectoryThrows) {
  CorpusSources sources = defaultSources();
  sources.node_modules = "/nonexistent/shufa/node_modules";
  EXPECT_THROW(Corpus{sources}, CorpusError);
  try {
    Corpus corpus(sources);
  } catch (const CorpusError& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/shufa/node_modules"), std::string::npos);
  }
}

TEST(CorpusSourcesTest, MissingTypeTableOrFontThrows) {
  CorpusSources sources = defaultSources();
  sources.types_tsv = "/nonexistent/stroke-types.tsv";
  EXPECT_THROW(Corpus{sources}, CorpusError);
  sources = defaultSources();
  sources.font_file = "/nonexistent/font.ttf";
  EXPECT_THROW(Corpus{sources}, CorpusError);
}

TEST(CorpusSourcesTest, OptionalSourcesMayBeLeftOut) {
  CorpusSources sources = defaultSources();
  sources.types_tsv.clear();
  sources.font_file.clear();
  const Corpus corpus(sources);
  const GroundTruth truth = corpus.render("永");
  EXPECT_TRUE(truth.type_names.empty());
  EXPECT_TRUE(truth.font_image.empty());
  EXPECT_EQ(truth.stroke_masks.size(), 5u);
}

}  // namespace
}  // namespace shufa::corpus
