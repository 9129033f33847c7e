// Photographs: lighting, grids, specks, and pages holding several characters.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "eval/degrade.hpp"
#include "eval/eval.hpp"

namespace shufa::decompose {
namespace {

const corpus::Corpus& sharedCorpus() {
  static const corpus::Corpus instance(corpus::defaultSources());
  return instance;
}

cv::Mat unionOf(const std::vector<cv::Mat>& masks) {
  cv::Mat all = cv::Mat::zeros(masks.front().size(), CV_8U);
  for (const auto& mask : masks) all |= mask;
  return all;
}

/// The page's ink against the ground truth's ink, for a degraded page.
double inkIoU(const eval::DegradedPage& page, const DecomposeParams& params = {}) {
  return eval::maskIoU(preparePage(page.image, params).ink, unionOf(page.stroke_masks));
}

TEST(PreparePage, CleanInkStaysAsItIs) {
  const corpus::GroundTruth truth = sharedCorpus().render("永", 300);
  const auto page = eval::degradePage(truth, {}, 1);
  EXPECT_GT(inkIoU(page), 0.97);
}

TEST(PreparePage, RemovesRedAndGreyGridsUnderTheInk) {
  const corpus::GroundTruth truth = sharedCorpus().render("国", 300);
  // Seeds 1 and 2 draw a red 田字格 and a grey dashed 米字格 (see degrade.cpp).
  for (std::uint64_t seed : {1, 2}) {
    SCOPED_TRACE(seed);
    const auto page = eval::degradePage(truth, {"grid"}, seed);
    EXPECT_GT(inkIoU(page), 0.93);
    DecomposeParams keep_everything;
    keep_everything.page.grid_min_stroke_width_px = 1e9;  // grid line removal off
    // The grey grid is ink to a threshold: without line removal the IoU is far lower.
    if (seed == 2) {
      EXPECT_LT(inkIoU(page, keep_everything), 0.85);
    }
  }
}

// The page's turn is read off its grid lines: a grid page turned by a known angle reads
// that angle (image frame, y down: OpenCV's counter-clockwise degrees turn x away from y),
// the page as drawn reads square, and a page without a grid reads nothing. A red grid is
// paper in the brightest channel from the start, so only a grey or black one tells.
TEST(PreparePage, ReadsHowFarTheGridIsTurned) {
  const corpus::GroundTruth truth = sharedCorpus().render("国", 300);
  for (std::uint64_t seed : {2}) {  // a grey dashed 米字格
    SCOPED_TRACE(seed);
    const cv::Mat square = eval::degradePage(truth, {"grid"}, seed).image;
    EXPECT_NEAR(preparePage(square).skew_rad, 0, 0.005);
    for (double degrees : {-5.0, -2.0, 3.0, 6.0}) {
      SCOPED_TRACE(degrees);
      const cv::Mat turn =
          cv::getRotationMatrix2D(cv::Point2f(square.cols / 2.f, square.rows / 2.f), degrees, 1.0);
      cv::Mat turned;
      cv::warpAffine(square, turned, turn, square.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                     cv::Scalar::all(255));
      EXPECT_NEAR(preparePage(turned).skew_rad, -degrees * CV_PI / 180, 0.0122);  // 0.7 deg
    }
  }
  EXPECT_EQ(preparePage(eval::degradePage(truth, {}, 1).image).skew_rad, 0);
}

TEST(PreparePage, EvensOutShadowsTextureAndNoise) {
  const corpus::GroundTruth truth = sharedCorpus().render("是", 300);
  for (const char* degradation : {"lighting", "texture", "noise", "jpeg", "blur"}) {
    SCOPED_TRACE(degradation);
    EXPECT_GT(inkIoU(eval::degradePage(truth, {degradation}, 4)), 0.9);
  }
  EXPECT_GT(inkIoU(eval::degradePage(truth, eval::degradationNames(), 4)), 0.85);
}

TEST(PreparePage, OddShapesAreClearErrorsOrWork) {
  // Long thin strips once shrank a side to nothing inside OpenCV.
  for (const cv::Size size : {cv::Size(1000, 1), cv::Size(1000, 3), cv::Size(3, 900)}) {
    cv::Mat strip(size, CV_8U, cv::Scalar(255));
    strip(cv::Rect(0, 0, size.width / 2 + 1, size.height / 2 + 1)).setTo(0);
    try {
      decompose(strip);
    } catch (const DecomposeError& error) {
      EXPECT_EQ(std::string(error.what()).find('\n'), std::string::npos) << error.what();
    }
  }
  // Nearly all ink (an under-exposed photo) once took minutes in the grid search: the
  // stroke width is now bounded by the image, and the page is cleaned at once.
  cv::Mat dark(1500, 1500, CV_8U, cv::Scalar(0));
  dark.at<unsigned char>(3, 3) = 255;
  EXPECT_LE(preparePage(dark).stroke_width_px, 1500 / 8.0);
}

TEST(PreparePage, MeasuresTheStrokeWidth) {
  cv::Mat image(300, 300, CV_8U, cv::Scalar(255));
  cv::rectangle(image, cv::Rect(40, 100, 220, 20), cv::Scalar(0), cv::FILLED);
  cv::rectangle(image, cv::Rect(140, 30, 20, 240), cv::Scalar(0), cv::FILLED);
  EXPECT_NEAR(preparePage(image).stroke_width_px, 20, 3);
}

TEST(PreparePage, ReadsHowBlurredTheEdgesAre) {
  // A ring and a slanted bar: their edges cross pixels at every offset, as a photo's do.
  cv::Mat sharp(300, 300, CV_8U, cv::Scalar(255));
  cv::circle(sharp, {150, 150}, 100, cv::Scalar(0), 20, cv::LINE_AA);
  cv::line(sharp, {70, 90}, {230, 200}, cv::Scalar(0), 20, cv::LINE_AA);
  const DecomposeParams params;
  // Anti-aliased but sharp: left as it is.
  EXPECT_LT(preparePage(sharp, params).edge_blur_px, params.page.deblur_min_sigma_px);
  for (double sigma_px : {1.0, 2.0, 3.0}) {
    SCOPED_TRACE(sigma_px);
    cv::Mat blurred;
    cv::GaussianBlur(sharp, blurred, cv::Size(), sigma_px, sigma_px);
    EXPECT_NEAR(preparePage(blurred, params).edge_blur_px, sigma_px, 0.15 * sigma_px);
  }
}

// Golden: blurred pages, whose rounded corners (the top left of 口 and 日, where the 横折
// leaves the 竖) were not cut before the sharpening; each of these pages failed with it off.
TEST(DecomposePage, GoldenBlurredPhotos) {
  for (const auto& [character, seed] : {std::pair{"日", 2},
                                        {"日", 3},
                                        {"口", 2},
                                        {"口", 8},
                                        {"国", 1},
                                        {"国", 5},
                                        {"和", 2},
                                        {"和", 6}}) {
    SCOPED_TRACE(std::string(character) + " seed " + std::to_string(seed));
    const corpus::GroundTruth truth = sharedCorpus().render(character, 300);
    const auto page = eval::degradePage(truth, {"blur"}, seed);
    EXPECT_GE(preparePage(page.image).edge_blur_px, DecomposeParams{}.page.deblur_min_sigma_px);
    std::vector<cv::Mat> masks;
    for (const auto& stroke : decompose(page.image).strokes) masks.push_back(stroke.mask_input);
    EXPECT_TRUE(eval::scoreCharacter(masks, page.stroke_masks).exact());
  }
}

cv::Mat twoCharacters(const std::string& left, const std::string& right,
                      std::vector<cv::Mat>* left_masks, std::vector<cv::Mat>* right_masks) {
  const corpus::GroundTruth a = sharedCorpus().render(left, 200);
  const corpus::GroundTruth b = sharedCorpus().render(right, 200);
  cv::Mat page(260, 480, CV_8U, cv::Scalar(255));
  const cv::Rect where_a(20, 30, 200, 200), where_b(260, 30, 200, 200);
  a.outline_image.copyTo(page(where_a));
  b.outline_image.copyTo(page(where_b));
  auto place = [&](const std::vector<cv::Mat>& masks, cv::Rect where, std::vector<cv::Mat>* out) {
    for (const auto& mask : masks) {
      cv::Mat placed = cv::Mat::zeros(page.size(), CV_8U);
      mask.copyTo(placed(where));
      out->push_back(placed);
    }
  };
  place(a.stroke_masks, where_a, left_masks);
  place(b.stroke_masks, where_b, right_masks);
  return page;
}

TEST(DecomposePage, FindsTwoCharactersInReadingOrder) {
  std::vector<cv::Mat> left, right;
  const cv::Mat image = twoCharacters("十", "人", &left, &right);
  const PageDecomposition page = decomposePage(image);
  ASSERT_EQ(page.characters.size(), 2u);
  ASSERT_EQ(page.page.characters.size(), 2u);
  EXPECT_LT(page.page.characters[0].x, page.page.characters[1].x);
  for (size_t c = 0; c < 2; ++c) {
    std::vector<cv::Mat> masks;
    for (const auto& stroke : page.characters[c].strokes) {
      ASSERT_EQ(stroke.mask_input.size(), image.size());  // the photo's own frame
      masks.push_back(stroke.mask_input);
    }
    EXPECT_TRUE(eval::scoreCharacter(masks, c == 0 ? left : right).exact()) << "character " << c;
  }
}

TEST(DecomposePage, KeepsTheSeparatePartsOfOneCharacterTogether) {
  // 小, 川, 三 and 八 are several pieces of ink each, but one character.
  for (const char* character : {"小", "川", "三", "八", "心"}) {
    SCOPED_TRACE(character);
    const corpus::GroundTruth truth = sharedCorpus().render(character, 300);
    const auto page = eval::degradePage(truth, {}, 3);
    const PageDecomposition result = decomposePage(page.image);
    EXPECT_EQ(result.characters.size(), 1u);
  }
}

// Golden: photographed-style pages (practice grid, shadow, texture, rotation, blur, noise,
// JPEG, all at once). 大 and 木 are not here: their crossings still fail on some pages (see
// docs/benchmarks.md for the rate over the top 3,500).
TEST(DecomposePage, GoldenPhotosWithGrid) {
  for (const auto& [character, seed] :
       {std::pair{"十", 6}, {"十", 8}, {"王", 6}, {"王", 8}, {"口", 3}, {"口", 7}, {"和", 5}}) {
    SCOPED_TRACE(std::string(character) + " seed " + std::to_string(seed));
    const corpus::GroundTruth truth = sharedCorpus().render(character, 300);
    const auto page = eval::degradePage(truth, eval::degradationNames(), seed);
    const DecompositionResult result = decompose(page.image);
    std::vector<cv::Mat> masks;
    for (const auto& stroke : result.strokes) masks.push_back(stroke.mask_input);
    const eval::CharacterScore score = eval::scoreCharacter(masks, page.stroke_masks);
    EXPECT_TRUE(score.exact());
    for (double iou : score.truth_iou) EXPECT_GT(iou, 0.75);
  }
}

TEST(DecomposePage, RefusesPagesWhoseMasksWouldNotFit) {
  std::vector<cv::Mat> left, right;
  const cv::Mat image = twoCharacters("十", "人", &left, &right);
  DecomposeParams small_budget;
  small_budget.page.max_page_mask_megapixels = 2 * 12 * image.total() / 1e6 - 0.1;
  try {
    decomposePage(image, small_budget);
    ADD_FAILURE() << "a page over its mask budget was decomposed";
  } catch (const DecomposeError& error) {
    EXPECT_NE(std::string(error.what()).find("crop"), std::string::npos) << error.what();
  }
  small_budget.page.max_page_mask_megapixels += 0.2;
  EXPECT_EQ(decomposePage(image, small_budget).characters.size(), 2u);
}

// A large page is cleaned at the scale its strokes need (cleaning a 7000 px page at its own
// scale took a minute) and mapped back: every frame stays the input's.
TEST(DecomposePage, ALargePageIsCleanedSmallerAndMappedBack) {
  std::vector<cv::Mat> left, right;
  const cv::Mat small = twoCharacters("十", "人", &left, &right);
  constexpr double kZoom = 6;
  cv::Mat image;
  cv::resize(small, image, cv::Size(), kZoom, kZoom, cv::INTER_LINEAR);
  const DecomposeParams params;
  ASSERT_GT(image.total(), params.page.prepare_max_megapixels * 1e6);
  auto zoomed = [&](std::vector<cv::Mat> masks) {
    for (cv::Mat& mask : masks) cv::resize(mask, mask, image.size(), 0, 0, cv::INTER_NEAREST);
    return masks;
  };
  const PageDecomposition page = decomposePage(image, params);
  EXPECT_EQ(page.page.ink.size(), image.size());
  EXPECT_EQ(page.page.ink_grey.size(), image.size());
  EXPECT_NEAR(page.page.stroke_width_px, kZoom * preparePage(small).stroke_width_px,
              0.15 * kZoom * preparePage(small).stroke_width_px);
  ASSERT_EQ(page.characters.size(), 2u);
  for (size_t c = 0; c < 2; ++c) {
    SCOPED_TRACE(c);
    const cv::Rect box = page.boxes[c];
    const cv::Rect small_box = decomposePage(small).boxes[c];
    EXPECT_NEAR(box.x, kZoom * small_box.x, 2 * kZoom);
    EXPECT_NEAR(box.width, kZoom * small_box.width, 2 * kZoom);
    std::vector<cv::Mat> masks;
    for (const auto& stroke : page.characters[c].strokes) {
      ASSERT_EQ(stroke.mask_input.size(), image.size());
      masks.push_back(stroke.mask_input);
    }
    const auto score = eval::scoreCharacter(masks, zoomed(c == 0 ? left : right));
    EXPECT_TRUE(score.exact());
    for (double iou : score.truth_iou) EXPECT_GT(iou, 0.9);
  }
}

TEST(DecomposePage, StopsOnceItsDeadlineHasPassed) {
  DecomposeParams params;
  params.deadline = std::chrono::steady_clock::now();
  const cv::Mat image = sharedCorpus().render("永", 300).outline_image;
  try {
    decomposePage(image, params);
    ADD_FAILURE() << "decomposed past its deadline";
  } catch (const DecomposeError& error) {
    EXPECT_NE(std::string(error.what()).find("ran out of time"), std::string::npos) << error.what();
  }
  params.deadline = std::chrono::steady_clock::now() + std::chrono::minutes(1);
  EXPECT_EQ(decomposePage(image, params).characters.size(), 1u);
}

TEST(DecomposePage, BlankPageIsAnError) {
  const cv::Mat blank(200, 200, CV_8UC3, cv::Scalar(230, 240, 250));
  EXPECT_THROW(decomposePage(blank), DecomposeError);
}

}  // namespace
}  // namespace shufa::decompose
