// Binarisation and the 160 x 160 working frame (II-C-1).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>

#include "decompose/steps.hpp"
#include "math/mask_box.hpp"

namespace shufa::decompose {
namespace {

// Below this grey-level spread there is nothing but paper (or nothing but ink).
constexpr double kMinContrast = 24;

/// Otsu's threshold of an 8-bit image, as cv::threshold computes it.
double otsuThreshold(const cv::Mat& grey) {
  cv::Mat discard;
  return cv::threshold(grey, discard, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
}

}  // namespace

double inkThreshold(const cv::Mat& grey) {
  CV_Assert(grey.type() == CV_8UC1);
  // Everything below is read off the grey-level histogram: one pass over the image.
  std::array<long long, 256> histogram{};
  for (int y = 0; y < grey.rows; ++y) {
    const unsigned char* row = grey.ptr<unsigned char>(y);
    for (int x = 0; x < grey.cols; ++x) ++histogram[row[x]];
  }
  int lowest = 0, highest = 255;
  while (lowest < 255 && histogram[lowest] == 0) ++lowest;
  while (highest > 0 && histogram[highest] == 0) --highest;
  if (highest - lowest < kMinContrast) {
    throw DecomposeError("blank image: no ink found (grey levels span only " +
                         std::to_string(std::max(0, highest - lowest)) + ")");
  }
  const double otsu = otsuThreshold(grey);
  // Otsu splits at the darker class's top level (0 for a pure black-on-white image), which
  // would count only fully black pixels as ink once the image is resampled. The midpoint
  // between the two class means splits anti-aliased edges fairly.
  long long ink_count = 0, ink_sum = 0, paper_count = 0, paper_sum = 0;
  for (int level = 0; level < 256; ++level) {
    // Paper is what Otsu's binary threshold sets: grey above the threshold.
    if (level > otsu) {
      paper_count += histogram[level];
      paper_sum += histogram[level] * level;
    } else {
      ink_count += histogram[level];
      ink_sum += histogram[level] * level;
    }
  }
  // cv::mean's convention: an empty class has mean 0.
  const double ink_mean = ink_count > 0 ? static_cast<double>(ink_sum) / ink_count : 0;
  const double paper_mean = paper_count > 0 ? static_cast<double>(paper_sum) / paper_count : 0;
  return std::max(otsu, (ink_mean + paper_mean) / 2);
}

void dropSpecks(cv::Mat& binary, int min_area_px) {
  if (min_area_px <= 1) return;
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8);
  std::vector<unsigned char> keep(count, 0);
  bool any_speck = false;
  for (int i = 1; i < count; ++i) {
    keep[i] = stats.at<int>(i, cv::CC_STAT_AREA) >= min_area_px;
    any_speck = any_speck || !keep[i];
  }
  if (!any_speck) return;
  for (int y = 0; y < binary.rows; ++y) {
    const int* label = labels.ptr<int>(y);
    unsigned char* pixel = binary.ptr<unsigned char>(y);
    for (int x = 0; x < binary.cols; ++x) pixel[x] = keep[label[x]] ? pixel[x] : 0;
  }
}

cv::Mat binarize(const cv::Mat& grey, double threshold, int min_area_px) {
  cv::Mat binary;
  cv::threshold(grey, binary, threshold, 255, cv::THRESH_BINARY_INV);
  dropSpecks(binary, min_area_px);
  return binary;
}

WorkingFrame toWorkingFrame(const cv::Mat& grey, const cv::Mat& binary_input, double threshold,
                            const DecomposeParams& params) {
  const cv::Rect ink = math::maskBox(binary_input);
  if (ink.area() == 0) throw DecomposeError("blank image: no ink found");
  const int inner_px = params.page.working_size_px - 2 * params.page.margin_px;
  if (inner_px < 8) throw DecomposeError("working frame too small for its margin");

  // working = (input - ink centre) * scale + frame centre, on pixel centres.
  const double scale = inner_px / static_cast<double>(std::max(ink.width, ink.height));
  const cv::Point2d ink_centre(ink.x + (ink.width - 1) / 2.0, ink.y + (ink.height - 1) / 2.0);
  const double frame_centre = (params.page.working_size_px - 1) / 2.0;

  // Crop a little beyond the ink first so that smoothing a large photo stays cheap.
  const int pad = static_cast<int>(std::ceil(params.page.margin_px / scale)) + 2;
  const cv::Rect crop = math::grownWithin(ink, pad, grey.size());
  cv::Mat source = grey(crop).clone();
  if (scale < 1) {
    // Anti-aliasing before shrinking: thin strokes must not vanish between samples.
    const double sigma = 0.45 / scale;
    cv::GaussianBlur(source, source, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  }
  const cv::Point2d crop_centre = ink_centre - cv::Point2d(crop.x, crop.y);
  cv::Mat to_working = (cv::Mat_<double>(2, 3) << scale, 0, frame_centre - crop_centre.x * scale, 0,
                        scale, frame_centre - crop_centre.y * scale);

  WorkingFrame frame;
  cv::warpAffine(source, frame.grey, to_working,
                 cv::Size(params.page.working_size_px, params.page.working_size_px),
                 cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(255));
  frame.binary = binarize(frame.grey, threshold, params.page.min_component_area_px);
  frame.transform.scale = 1.0 / scale;
  frame.transform.offset = ink_centre - cv::Point2d(frame_centre, frame_centre) / scale;
  return frame;
}

}  // namespace shufa::decompose
