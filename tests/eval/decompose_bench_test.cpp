// The decomposition benchmark's bookkeeping, driven by a fake corpus and decomposer.
#include "eval/decompose_bench.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>

namespace shufa::eval {
namespace {

enum class Mode { kExact, kDropLast, kThrowDecompose, kThrowOther, kWrongSize };

struct FakeCharacter {
  std::string name;
  int strokes = 1;
  Mode outline = Mode::kExact;
  Mode font = Mode::kExact;
  int cross_corners = 0;
  int holes = 0;
  bool has_font = true;
  bool render_throws = false;
};

// 一 in domain; 二 misses a stroke, too many corners; 三 fails on both inputs; 口 has a
// hole and no glyph; 十 sits on the 5-corner boundary with a bad font result; X has no
// ground truth. Stroke counts cover every bucket.
const std::vector<FakeCharacter> kCharacters = {
    {"一", 1, Mode::kExact, Mode::kExact, 0, 0, true, false},
    {"二", 6, Mode::kDropLast, Mode::kExact, 7, 0, true, false},
    {"三", 10, Mode::kThrowDecompose, Mode::kThrowOther, 0, 0, true, false},
    {"口", 13, Mode::kExact, Mode::kExact, 0, 1, false, false},
    {"十", 2, Mode::kExact, Mode::kWrongSize, 5, 0, true, false},
    {"X", 1, Mode::kExact, Mode::kExact, 0, 0, true, true},
};

constexpr int kFrame = 64;

cv::Mat barMask(int k) {
  cv::Mat mask(kFrame, kFrame, CV_8U, cv::Scalar(0));
  mask(cv::Rect(2, 4 * k + 1, 60, 2)).setTo(255);
  return mask;
}

/// The image carries the fake character's index at (0, 0) and 0 / 1 for outline / font at
/// (0, 1), so the fake decomposer knows what it was given.
cv::Mat taggedImage(int index, bool font) {
  cv::Mat image(kFrame, kFrame, CV_8U, cv::Scalar(255));
  image.at<unsigned char>(0, 0) = static_cast<unsigned char>(index);
  image.at<unsigned char>(0, 1) = font ? 1 : 0;
  return image;
}

struct Fakes {
  std::atomic<int> outline_calls{0};
  std::atomic<int> font_calls{0};

  DecomposeBenchStages stages() {
    DecomposeBenchStages stages;
    stages.render = [](const std::string& character) {
      for (size_t i = 0; i < kCharacters.size(); ++i) {
        const FakeCharacter& fake = kCharacters[i];
        if (fake.name != character) continue;
        if (fake.render_throws) throw corpus::CorpusError("no record for " + character);
        corpus::GroundTruth truth;
        truth.character = character;
        truth.rank = static_cast<int>(i) + 1;
        truth.outline_image = taggedImage(static_cast<int>(i), false);
        if (fake.has_font) truth.font_image = taggedImage(static_cast<int>(i), true);
        for (int k = 0; k < fake.strokes; ++k) truth.stroke_masks.push_back(barMask(k));
        return truth;
      }
      throw corpus::CorpusError("unknown " + character);
    };
    stages.decompose = [this](const cv::Mat& image, const decompose::DecomposeParams&) {
      const FakeCharacter& fake = kCharacters.at(image.at<unsigned char>(0, 0));
      const bool font = image.at<unsigned char>(0, 1) == 1;
      ++(font ? font_calls : outline_calls);
      const Mode mode = font ? fake.font : fake.outline;
      if (mode == Mode::kThrowDecompose) throw decompose::DecomposeError("blank image");
      if (mode == Mode::kThrowOther) throw std::runtime_error("unexpected");
      decompose::DecompositionResult result;
      result.cross_corners.resize(fake.cross_corners);
      result.hole_count = fake.holes;
      const int strokes = mode == Mode::kDropLast ? fake.strokes - 1 : fake.strokes;
      for (int k = 0; k < strokes; ++k) {
        decompose::Stroke stroke;
        stroke.mask_input =
            mode == Mode::kWrongSize ? cv::Mat(8, 8, CV_8U, cv::Scalar(255)) : barMask(k);
        result.strokes.push_back(stroke);
      }
      return result;
    };
    return stages;
  }
};

std::vector<std::string> allNames() {
  std::vector<std::string> names;
  for (const FakeCharacter& fake : kCharacters) names.push_back(fake.name);
  return names;
}

std::vector<std::string> namesOf(const nlohmann::json& list) {
  std::vector<std::string> names;
  for (const auto& entry : list) names.push_back(entry.at("character").get<std::string>());
  return names;
}

/// The report without anything that depends on the clock or the thread count.
nlohmann::json withoutTimings(nlohmann::json json) {
  if (json.is_object()) {
    for (const char* key : {"mean_ms", "median_ms", "p99_ms", "characters_per_second", "ms",
                            "wall_seconds", "threads"}) {
      json.erase(key);
    }
    for (auto& [key, value] : json.items()) value = withoutTimings(value);
  } else if (json.is_array()) {
    for (auto& value : json) value = withoutTimings(value);
  }
  return json;
}

TEST(EvalBenchTest, StrokeCountBuckets) {
  EXPECT_EQ(strokeCountBucket(1), "1-4");
  EXPECT_EQ(strokeCountBucket(4), "1-4");
  EXPECT_EQ(strokeCountBucket(5), "5-8");
  EXPECT_EQ(strokeCountBucket(8), "5-8");
  EXPECT_EQ(strokeCountBucket(9), "9-12");
  EXPECT_EQ(strokeCountBucket(12), "9-12");
  EXPECT_EQ(strokeCountBucket(13), "13+");
  EXPECT_EQ(strokeCountBucket(30), "13+");
}

TEST(EvalBenchTest, PaperDomain) {
  decompose::DecompositionResult result;
  result.cross_corners.resize(5);
  EXPECT_TRUE(inPaperDomain(result));
  result.cross_corners.resize(6);
  EXPECT_FALSE(inPaperDomain(result));
  result.cross_corners.clear();
  result.hole_count = 1;
  EXPECT_FALSE(inPaperDomain(result));
}

TEST(EvalBenchTest, ReportsOutlineInput) {
  Fakes fakes;
  DecomposeBenchOptions options;
  options.inputs = {"outline", "font"};
  options.worst_count = 2;
  const nlohmann::json report = runDecomposeBench(allNames(), fakes.stages(), options);

  EXPECT_EQ(report.at("method"), "bridges");  // the default
  EXPECT_EQ(report.at("characters"), 6);
  EXPECT_EQ(report.at("characters_scored"), 5);
  EXPECT_EQ(namesOf(report.at("skipped")), std::vector<std::string>{"X"});
  EXPECT_EQ(report.at("domain").at("in_domain"), 2);  // 一, 十
  EXPECT_EQ(report.at("domain").at("outside"), 3);    // 二 corners, 三 failed, 口 hole
  EXPECT_EQ(report.at("params").at("working_size_px"), 160);

  const nlohmann::json& outline = report.at("inputs").at("outline");
  const nlohmann::json& overall = outline.at("overall");
  EXPECT_EQ(overall.at("characters"), 5);
  EXPECT_EQ(overall.at("truth_strokes"), 32);
  EXPECT_EQ(overall.at("predicted_strokes"), 21);  // 三 failed: zero predicted
  EXPECT_EQ(overall.at("matched"), 21);
  EXPECT_EQ(overall.at("exact"), 3);
  EXPECT_EQ(overall.at("timed_calls"), 5);
  EXPECT_GE(overall.at("median_ms").get<double>(), 0);
  EXPECT_EQ(outline.at("failures"), 1);
  EXPECT_EQ(outline.at("errors"), 0);
  EXPECT_EQ(outline.at("no_input"), 0);
  ASSERT_EQ(outline.at("failure_examples").size(), 1u);
  EXPECT_EQ(outline.at("failure_examples")[0].at("character"), "三");
  EXPECT_EQ(outline.at("failure_examples")[0].at("message"), "blank image");

  const nlohmann::json& buckets = outline.at("by_stroke_count");
  EXPECT_EQ(buckets.at("1-4").at("characters"), 2);
  EXPECT_EQ(buckets.at("5-8").at("characters"), 1);
  EXPECT_EQ(buckets.at("5-8").at("exact"), 0);
  EXPECT_EQ(buckets.at("9-12").at("characters"), 1);
  EXPECT_EQ(buckets.at("13+").at("characters"), 1);
  EXPECT_EQ(buckets.at("13+").at("exact"), 1);

  EXPECT_EQ(outline.at("by_domain").at("in_domain").at("characters"), 2);
  EXPECT_EQ(outline.at("by_domain").at("in_domain").at("exact"), 2);
  EXPECT_EQ(outline.at("by_domain").at("outside").at("characters"), 3);
  EXPECT_EQ(outline.at("by_domain").at("outside").at("exact"), 1);

  // Worst first: the failure (IoU 0), then the missed stroke; cut to worst_count.
  EXPECT_EQ(namesOf(outline.at("worst")), (std::vector<std::string>{"三", "二"}));
  EXPECT_EQ(outline.at("worst")[0].at("problem"), "failure");
  EXPECT_EQ(outline.at("worst")[1].at("predicted_strokes"), 5);
  EXPECT_NEAR(outline.at("worst")[1].at("mean_iou").get<double>(), 5.0 / 6.0, 1e-12);
}

TEST(EvalBenchTest, ReportsFontInputWithOutlineDomain) {
  Fakes fakes;
  DecomposeBenchOptions options;
  options.inputs = {"font"};
  options.method = "paper";
  options.params.method = decompose::Method::kPaper;
  const nlohmann::json report = runDecomposeBench(allNames(), fakes.stages(), options);

  // Domain membership still comes from decomposing the outlines.
  EXPECT_EQ(fakes.outline_calls, 5);
  EXPECT_EQ(fakes.font_calls, 4);
  EXPECT_EQ(report.at("domain").at("in_domain"), 2);
  // Benchmarking another method, the paper's method still decides the domain (untimed).
  Fakes bridged;
  DecomposeBenchOptions bridge_options;
  bridge_options.inputs = {"outline"};
  const nlohmann::json bridge_report =
      runDecomposeBench(allNames(), bridged.stages(), bridge_options);
  EXPECT_EQ(bridged.outline_calls, 5 + 4);  // 5 characters, 4 of them decomposable
  EXPECT_EQ(bridge_report.at("domain").at("in_domain"), 2);
  EXPECT_FALSE(report.at("inputs").contains("outline"));

  const nlohmann::json& font = report.at("inputs").at("font");
  EXPECT_EQ(font.at("no_input"), 1);  // 口 has no glyph
  EXPECT_EQ(font.at("overall").at("characters"), 4);
  EXPECT_EQ(font.at("overall").at("exact"), 2);  // 一, 二
  EXPECT_EQ(font.at("failures"), 0);
  EXPECT_EQ(font.at("errors"), 2);  // 三 threw, 十 gave masks of the wrong size
  EXPECT_EQ(font.at("by_domain").at("in_domain").at("characters"), 2);
  EXPECT_EQ(font.at("by_domain").at("in_domain").at("exact"), 1);
  EXPECT_EQ(namesOf(font.at("failure_examples")), (std::vector<std::string>{"三", "十"}));
  EXPECT_EQ(namesOf(font.at("worst")), (std::vector<std::string>{"三", "十", "一", "二"}));
}

TEST(EvalBenchTest, ThreadsGiveTheSameReport) {
  Fakes single_fakes, threaded_fakes;
  DecomposeBenchOptions options;
  const nlohmann::json single = runDecomposeBench(allNames(), single_fakes.stages(), options);
  options.threads = 4;
  int last_done = 0, calls = 0;
  options.progress = [&](int done, int total) {
    EXPECT_EQ(total, 6);
    EXPECT_GT(done, last_done);
    last_done = done;
    ++calls;
  };
  const nlohmann::json threaded = runDecomposeBench(allNames(), threaded_fakes.stages(), options);
  EXPECT_EQ(threaded.at("threads"), 4);
  EXPECT_EQ(calls, 6);
  EXPECT_EQ(last_done, 6);
  EXPECT_EQ(withoutTimings(single), withoutTimings(threaded));
}

TEST(EvalBenchTest, EmptyCharacterList) {
  Fakes fakes;
  const nlohmann::json report = runDecomposeBench({}, fakes.stages(), {});
  EXPECT_EQ(report.at("characters"), 0);
  EXPECT_EQ(report.at("inputs").at("outline").at("overall").at("characters"), 0);
  EXPECT_NO_THROW(report.dump());
}

TEST(EvalBenchTest, RejectsBadOptions) {
  Fakes fakes;
  auto run = [&](const DecomposeBenchOptions& options) {
    return runDecomposeBench(allNames(), fakes.stages(), options);
  };
  DecomposeBenchOptions options;
  options.inputs = {"pencil"};
  EXPECT_THROW(run(options), std::invalid_argument);
  options.inputs = {"outline", "outline"};
  EXPECT_THROW(run(options), std::invalid_argument);
  options.inputs = {};
  EXPECT_THROW(run(options), std::invalid_argument);
  options = {};
  options.method = "neural";
  EXPECT_THROW(run(options), std::invalid_argument);
  options = {};
  options.threads = 0;
  EXPECT_THROW(run(options), std::invalid_argument);
  EXPECT_THROW(runDecomposeBench(allNames(), DecomposeBenchStages{}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace shufa::eval
