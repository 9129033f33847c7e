// Photographed pages: even out the lighting, drop coloured and thin grid lines and specks,
// and find the characters (docs/algorithms.md, "Photographs").
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "decompose/steps.hpp"
#include "math/mask_box.hpp"

namespace shufa::decompose {
namespace {

int odd(double value) { return std::max(3, static_cast<int>(std::lround(value)) | 1); }

/// image resized by factor, each side at least 1 px (a long thin strip must not vanish).
cv::Mat resizedBy(const cv::Mat& image, double factor, int interpolation) {
  const cv::Size size(std::max(1, static_cast<int>(std::lround(image.cols * factor))),
                      std::max(1, static_cast<int>(std::lround(image.rows * factor))));
  cv::Mat resized;
  cv::resize(image, resized, size, 0, 0, interpolation);
  return resized;
}

/// Darkness that ignores hue: the brightest channel, so red or blue grid lines read as paper.
cv::Mat brightestChannel(const cv::Mat& eight_bit) {
  if (eight_bit.channels() == 1) return eight_bit.clone();
  std::vector<cv::Mat> channels;
  cv::split(eight_bit, channels);
  cv::Mat grey = channels[0];
  for (size_t c = 1; c < channels.size(); ++c) cv::max(grey, channels[c], grey);
  return grey;
}

/// Paper brightness everywhere: a closing wider than any stroke, smoothed, computed on a
/// reduced copy because lighting varies slowly.
cv::Mat paperBrightness(const cv::Mat& grey, double kernel_px) {
  const double shrink = std::min(1.0, 128.0 / std::max(grey.cols, grey.rows));
  cv::Mat small = resizedBy(grey, shrink, cv::INTER_AREA);
  const int kernel = odd(kernel_px * shrink);
  cv::morphologyEx(small, small, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(kernel, kernel)),
                   cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  cv::blur(small, small, cv::Size(kernel, kernel), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::Mat background;
  cv::resize(small, background, grey.size(), 0, 0, cv::INTER_LINEAR);
  return background;
}

/// Whether every pixel is 0 or 255.
bool isBlackAndWhite(const cv::Mat& grey) {
  for (int y = 0; y < grey.rows; ++y) {
    const unsigned char* row = grey.ptr<unsigned char>(y);
    for (int x = 0; x < grey.cols; ++x) {
      if (row[x] != 0 && row[x] != 255) return false;
    }
  }
  return true;
}

/// grey / paper * 255: paper becomes white under any smooth lighting.
cv::Mat evenLighting(const cv::Mat& grey, const cv::Mat& paper) {
  cv::Mat grey_f, paper_f, even;
  grey.convertTo(grey_f, CV_32F);
  paper.convertTo(paper_f, CV_32F);
  cv::max(paper_f, 1.0, paper_f);
  cv::divide(grey_f, paper_f, even, 255.0);
  even.convertTo(even, CV_8U);  // saturates at 255
  return even;
}

/// Typical stroke width: distances to paper inside ink are spread evenly up to half the
/// width, so their 90th percentile is 0.45 widths. Grid lines are too thin to move it.
double typicalStrokeWidth(const cv::Mat& binary) {
  cv::Mat distance;
  cv::distanceTransform(binary, distance, cv::DIST_L2, cv::DIST_MASK_3);
  // Quarter-pixel histogram: exact enough, and no copy of every distance.
  constexpr int kBinsPerPixel = 4;
  std::vector<long> histogram;
  long inside = 0;
  for (int y = 0; y < distance.rows; ++y) {
    const float* row = distance.ptr<float>(y);
    for (int x = 0; x < distance.cols; ++x) {
      if (row[x] <= 0) continue;
      const size_t bin = static_cast<size_t>(row[x] * kBinsPerPixel);
      if (bin >= histogram.size()) histogram.resize(bin + 1, 0);
      ++histogram[bin];
      ++inside;
    }
  }
  if (inside == 0) return 0;
  long seen = 0;
  size_t bin = 0;
  while (bin < histogram.size() && (seen += histogram[bin]) < inside * 9 / 10) ++bin;
  return (bin + 0.5) / kBinsPerPixel / 0.45;
}

bool nearGridAngle(const cv::Vec4i& line, double tolerance_rad) {
  const double angle = std::atan2(line[3] - line[1], line[2] - line[0]);
  const double quarter = CV_PI / 4;
  const double off = std::abs(std::remainder(angle, quarter));
  return off <= tolerance_rad;
}

/// The grid lines a page holds: the pixels to remove, how many segments, and how far they
/// are turned from the axes.
struct GridLines {
  cv::Mat pixels;
  int count = 0;
  double skew_rad = 0;  ///< Length-weighted median of the segments' turn (image frame).
};

/// Grid lines: long straight runs of ink thinner than half a stroke, dashed or solid, at
/// the angles a 田字格 or 米字格 uses.
GridLines findGridLines(const cv::Mat& binary, double stroke_width_px,
                        const DecomposeParams& params) {
  const int opening = odd(stroke_width_px * params.page.grid_max_width_ratio);
  cv::Mat thick, thin;
  // Beyond the border is paper: a line along the edge is thin too.
  cv::morphologyEx(binary, thick, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(opening, opening)),
                   cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::subtract(binary, thick, thin);
  // Lines are found on a copy where strokes are about 12 px wide: the Hough transform's
  // cost grows with the pixel count, and any thin pixel marks its block.
  const double shrink = std::min(1.0, 12.0 / stroke_width_px);
  cv::Mat thin_small = thin;
  if (shrink < 1) {
    thin_small = resizedBy(thin, shrink, cv::INTER_AREA) > 0;
  }
  const double min_length = params.page.grid_min_length_strokes * stroke_width_px * shrink;
  std::vector<cv::Vec4i> lines;
  cv::HoughLinesP(thin_small, lines, 1, CV_PI / 360, std::max(10, static_cast<int>(min_length / 2)),
                  min_length, 1.5 * stroke_width_px * shrink);
  cv::Mat band = cv::Mat::zeros(binary.size(), CV_8U);
  GridLines grid;
  std::vector<std::pair<double, double>> turns;  // (radians off the nearest axis, length)
  const double reach = binary.cols + binary.rows;
  for (const auto& line : lines) {
    if (!nearGridAngle(line, 0.12)) continue;
    ++grid.count;
    const double angle = std::atan2(line[3] - line[1], line[2] - line[0]);
    turns.emplace_back(std::remainder(angle, CV_PI / 4),
                       std::hypot(line[2] - line[0], line[3] - line[1]));
    // A grid line runs on across the cell, also where a stroke hides or splits it.
    const cv::Point2d a = cv::Point2d(line[0] + 0.5, line[1] + 0.5) / shrink,
                      b = cv::Point2d(line[2] + 0.5, line[3] + 0.5) / shrink;
    const cv::Point2d along = (b - a) / std::max(1e-9, cv::norm(b - a));
    cv::line(band, a - along * reach, b + along * reach, cv::Scalar(255),
             std::max(3, std::max(opening, static_cast<int>(std::ceil(2 / shrink)))), cv::LINE_8);
  }
  cv::bitwise_and(thin, band, grid.pixels);
  if (!turns.empty()) {
    std::sort(turns.begin(), turns.end());
    double total = 0, seen = 0;
    for (const auto& turn : turns) total += turn.second;
    for (const auto& [turn, length] : turns) {
      grid.skew_rad = turn;
      if ((seen += length) >= total / 2) break;
    }
  }
  return grid;
}

/// Standard deviation of the paper's grey level, a stroke width away from any ink.
double paperNoise(const cv::Mat& even_full, double threshold, double stroke_width_px) {
  // Noise is pixel-level: every n-th pixel (no averaging) keeps it and costs less.
  const double keep = std::min(1.0, 384.0 / std::max(even_full.cols, even_full.rows));
  cv::Mat even = even_full;
  if (keep < 1) even = resizedBy(even_full, keep, cv::INTER_NEAREST);
  stroke_width_px *= keep;
  cv::Mat near_ink;
  cv::threshold(even, near_ink, threshold, 255, cv::THRESH_BINARY_INV);
  const int reach = odd(2 * stroke_width_px);
  cv::dilate(near_ink, near_ink, cv::getStructuringElement(cv::MORPH_RECT, {reach, reach}));
  cv::Scalar mean, deviation;
  cv::meanStdDev(even, mean, deviation, ~near_ink);
  return deviation[0];
}

/// Gaussian sigma of the ink's edges: across a blurred step the grey passes from a quarter
/// to three quarters of the contrast over 1.35 sigma, so the pixels in that band per pixel
/// of outline measure it. A sharp (or binary) image reads 0.
double edgeBlurPx(const cv::Mat& even, const cv::Mat& binary) {
  // The ink's own level is read in its core, a few pixels in from the blurred rim.
  if (cv::countNonZero(binary) == 0) return 0;
  cv::Mat core;
  cv::erode(binary, core, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  if (cv::countNonZero(core) == 0) core = binary;  // strokes too thin to have a core
  const double ink_level = cv::mean(even, core)[0];
  const double contrast = 255 - ink_level;
  const cv::Mat transition =
      (even > ink_level + 0.25 * contrast) & (even < ink_level + 0.75 * contrast);
  const int transition_px = cv::countNonZero(transition);
  if (transition_px == 0) return 0;  // a binary image: no outline to trace
  std::vector<std::vector<cv::Point>> outlines;
  cv::findContours(binary.clone(), outlines, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
  double outline_px = 0;
  for (const auto& outline : outlines) outline_px += cv::arcLength(outline, true);
  return transition_px / (1.35 * std::max(1.0, outline_px));
}

/// Unsharp masking: grey + amount x (grey - its Gaussian blur). A blurred photo's rounded
/// concave corners come back sharp enough to be found and cut.
void sharpen(cv::Mat& grey, double sigma_px, double amount) {
  cv::Mat soft;
  cv::GaussianBlur(grey, soft, cv::Size(), sigma_px, sigma_px, cv::BORDER_REPLICATE);
  cv::addWeighted(grey, 1 + amount, soft, -amount, 0, grey);  // saturates to 0..255
}

/// Pieces of ink that are nowhere as thick as max_thickness_px (leftover lines and hairs):
/// those an erosion by that square wipes out completely.
void dropThinPieces(cv::Mat& binary, double max_thickness_px) {
  const int side = std::max(1, static_cast<int>(max_thickness_px));
  cv::Mat core;
  cv::erode(binary, core, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(side, side)));
  cv::Mat labels;
  const int count = cv::connectedComponents(binary, labels, 8, CV_32S);
  std::vector<unsigned char> thick(count, 0);
  for (int y = 0; y < binary.rows; ++y) {
    const int* label = labels.ptr<int>(y);
    const unsigned char* kept = core.ptr<unsigned char>(y);
    for (int x = 0; x < binary.cols; ++x) {
      if (kept[x]) thick[label[x]] = 1;
    }
  }
  for (int y = 0; y < binary.rows; ++y) {
    const int* label = labels.ptr<int>(y);
    unsigned char* pixel = binary.ptr<unsigned char>(y);
    for (int x = 0; x < binary.cols; ++x) {
      if (!thick[label[x]]) pixel[x] = 0;
    }
  }
}

/// Runs of non-empty entries in a projection, as [begin, end) pairs.
std::vector<std::pair<int, int>> occupiedRuns(const cv::Mat& projection) {
  std::vector<std::pair<int, int>> runs;
  const int n = static_cast<int>(projection.total());
  for (int i = 0; i < n;) {
    if (projection.at<int>(i) == 0) {
      ++i;
      continue;
    }
    const int begin = i;
    while (i < n && projection.at<int>(i) > 0) ++i;
    runs.emplace_back(begin, i);
  }
  return runs;
}

/// Neighbouring runs joined while the joined span stays within max_span (a character's
/// gaps are narrower than the character).
std::vector<std::pair<int, int>> joinRuns(const std::vector<std::pair<int, int>>& runs,
                                          double max_span) {
  std::vector<std::pair<int, int>> joined;
  for (const auto& run : runs) {
    if (!joined.empty() && run.second - joined.back().first <= max_span) {
      joined.back().second = run.second;
    } else {
      joined.push_back(run);
    }
  }
  return joined;
}

/// The longest side of the largest connected piece of ink: about one character.
double characterSize(const cv::Mat& binary) {
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8);
  int largest = 0;
  for (int i = 1; i < count; ++i) {
    largest = std::max(
        {largest, stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT)});
  }
  return largest;
}

}  // namespace

std::vector<cv::Rect> findCharacters(const cv::Mat& ink, const DecomposeParams& params) {
  std::vector<cv::Rect> characters;
  const double size = characterSize(ink);
  if (size == 0) return characters;
  const double max_span = params.page.character_max_span_ratio * size;
  cv::Mat rows;
  const cv::Mat ones = (ink != 0) / 255;  // any nonzero mask, 0/1 or 0/255
  cv::reduce(ones, rows, 1, cv::REDUCE_SUM, CV_32S);
  for (const auto& [top, bottom] : joinRuns(occupiedRuns(rows), max_span)) {
    cv::Mat columns;
    cv::reduce(ones.rowRange(top, bottom), columns, 0, cv::REDUCE_SUM, CV_32S);
    // A row is one character high, and characters are about as wide as they are high.
    const double row_span =
        params.page.character_max_span_ratio * std::max<double>(size, bottom - top);
    for (const auto& [left, right] : joinRuns(occupiedRuns(columns), row_span)) {
      const cv::Rect cell(left, top, right - left, bottom - top);
      const cv::Rect box = math::maskBox(ink(cell)) + cell.tl();
      if (box.area() > 0) characters.push_back(box);
    }
  }
  // Slivers next to a character (a stray mark, a grid remnant) are not characters.
  int largest_ink = 0;
  std::vector<int> ink_of;
  for (const auto& box : characters) {
    ink_of.push_back(cv::countNonZero(ink(box)));
    largest_ink = std::max(largest_ink, ink_of.back());
  }
  std::vector<cv::Rect> kept;
  for (size_t i = 0; i < characters.size(); ++i) {
    if (ink_of[i] >= params.page.character_min_ink_ratio * largest_ink)
      kept.push_back(characters[i]);
  }
  return kept;
}

namespace {

/// Cleaning at the image's own scale.
Page prepareAtOwnScale(const cv::Mat& image, const DecomposeParams& params) {
  Page page;
  const cv::Mat grey = brightestChannel(toEightBit(image));
  const double shorter_side = std::min(grey.cols, grey.rows);
  // Evening the lighting leaves black and white as they are (0 stays 0, 255 saturates), so
  // a black-and-white image, a rendering or a scan already thresholded, skips it.
  const bool black_and_white = isBlackAndWhite(grey);
  // First a paper estimate far wider than any stroke, to measure strokes; then one just
  // wide enough, which follows shadows more closely.
  cv::Mat even =
      black_and_white
          ? grey
          : evenLighting(grey,
                         paperBrightness(grey, params.page.background_kernel_ratio * shorter_side));
  auto inkOf = [&page](const cv::Mat& grey_image) {
    page.threshold = inkThreshold(grey_image);
    cv::Mat binary;
    cv::threshold(grey_image, binary, page.threshold, 255, cv::THRESH_BINARY_INV);
    return binary;
  };
  // Thresholding is redone only once `even` has changed since (most clean images never do).
  cv::Mat ink = inkOf(even);
  bool ink_outdated = false;
  // Strokes wider than an eighth of the image are not strokes; bounded, every window
  // below stays small.
  page.stroke_width_px = std::min(typicalStrokeWidth(ink), shorter_side / 8);
  const double fitted_kernel_px = params.page.background_kernel_strokes * page.stroke_width_px;
  if (!black_and_white && fitted_kernel_px > 0 &&
      fitted_kernel_px < params.page.background_kernel_ratio * shorter_side) {
    even = evenLighting(grey, paperBrightness(grey, fitted_kernel_px));
    ink_outdated = true;
  }
  checkDeadline(params, "evening the lighting");
  // Grid lines become paper before any smoothing can fuse them with the strokes they touch.
  if (page.stroke_width_px >= params.page.grid_min_stroke_width_px) {
    if (ink_outdated) ink = inkOf(even);
    ink_outdated = false;
    GridLines lines = findGridLines(ink, page.stroke_width_px, params);
    page.grid_lines = lines.count;
    page.skew_rad = lines.skew_rad;
    cv::Mat& grid = lines.pixels;
    cv::dilate(grid, grid, cv::Mat());  // with their anti-aliased rims
    if (cv::countNonZero(grid) > 0) {
      even.setTo(255, grid);
      ink_outdated = true;
    }
  }
  checkDeadline(params, "removing grid lines");
  // Noise and JPEG blocks make ragged edges, and every notch would look like a corner; a
  // clean image keeps its exact edges.
  const double smoothing_px = params.page.edge_smoothing_strokes * page.stroke_width_px;
  if (smoothing_px >= 0.5 &&
      paperNoise(even, page.threshold, page.stroke_width_px) >= params.page.noisy_paper_level) {
    cv::GaussianBlur(even, even, cv::Size(), smoothing_px, smoothing_px);
    ink_outdated = true;
  }
  // Blur (the camera's, or the smoothing above) rounds the concave corners where strokes
  // meet, and a rounded corner is neither found nor cut: sharpening at the scale of the
  // measured blur brings them back.
  cv::Mat binary = ink_outdated ? inkOf(even) : ink;
  page.edge_blur_px = edgeBlurPx(even, binary);
  if (page.edge_blur_px >= params.page.deblur_min_sigma_px) {
    // Only near the ink does sharpening change what is ink: the paper beyond 3 sigmas is
    // left alone (a 1000 px photo's filter is some 50 px wide).
    const double sigma_px = params.page.deblur_sigma_ratio * page.edge_blur_px;
    const int reach = static_cast<int>(std::ceil(3 * sigma_px)) + 1;
    cv::Mat region = even(math::grownWithin(math::maskBox(binary), reach, even.size()));
    sharpen(region, sigma_px, params.page.deblur_amount);
    binary = inkOf(even);
  }
  checkDeadline(params, "smoothing and sharpening");
  const double speck_side =
      (page.grid_lines > 0 ? params.page.grid_remnant_width_ratio : params.page.speck_width_ratio) *
      page.stroke_width_px;
  dropSpecks(binary, std::max(params.page.min_component_area_px,
                              static_cast<int>(std::lround(speck_side * speck_side))));
  if (page.stroke_width_px >= params.page.grid_min_stroke_width_px) {
    dropThinPieces(binary, params.page.thin_piece_strokes * page.stroke_width_px);
  }
  checkDeadline(params, "dropping specks");
  page.characters = findCharacters(binary, params);
  // Ink outside every character (a grid remnant, a mark at the edge) is not decomposed.
  cv::Mat in_characters = cv::Mat::zeros(binary.size(), CV_8U);
  for (const cv::Rect& box : page.characters) in_characters(box).setTo(255);
  binary &= in_characters;
  page.ink = binary;
  // Paper outside the ink (with its anti-aliased rim) is made pure white for decompose().
  cv::Mat near_ink;
  cv::dilate(binary, near_ink, cv::Mat());
  page.ink_grey = cv::Mat(even.size(), CV_8U, cv::Scalar(255));
  even.copyTo(page.ink_grey, near_ink);
  return page;
}

/// The scale a large page is cleaned at (DecomposeParams::prepare_max_megapixels), its
/// strokes measured on a copy of about a megapixel. 1 for pages within the limit.
double preparationScale(const cv::Mat& image, const DecomposeParams& params) {
  if (image.total() <= params.page.prepare_max_megapixels * 1e6) return 1;
  const double preview_scale = std::sqrt(1e6 / static_cast<double>(image.total()));
  const cv::Mat preview =
      resizedBy(brightestChannel(toEightBit(image)), preview_scale, cv::INTER_AREA);
  cv::Mat ink;
  cv::threshold(preview, ink, inkThreshold(preview), 255, cv::THRESH_BINARY_INV);
  const double stroke_width_px =
      std::min(typicalStrokeWidth(ink), std::min(preview.cols, preview.rows) / 8.0) / preview_scale;
  if (stroke_width_px <= 0) return 1;
  const double to_size = std::sqrt(params.page.prepare_max_megapixels * 1e6 / image.total());
  const double to_thinnest = params.page.prepare_min_stroke_width_px / stroke_width_px;
  const double to_widest = params.page.prepare_stroke_width_px / stroke_width_px;
  return std::min({1.0, to_widest, std::max(to_size, to_thinnest)});
}

/// A page cleaned at a smaller scale, brought to the input's size: the grey bilinear, ink
/// thresholded from it within the character boxes.
Page atInputSize(Page page, cv::Size input_size) {
  const double fx = static_cast<double>(input_size.width) / page.ink.cols;
  const double fy = static_cast<double>(input_size.height) / page.ink.rows;
  cv::Mat grey;
  cv::resize(page.ink_grey, grey, input_size, 0, 0, cv::INTER_LINEAR);
  cv::Mat in_characters = cv::Mat::zeros(input_size, CV_8U);
  const cv::Rect whole({0, 0}, input_size);
  for (cv::Rect& box : page.characters) {
    const int x0 = static_cast<int>(std::floor(box.x * fx));
    const int y0 = static_cast<int>(std::floor(box.y * fy));
    const int x1 = static_cast<int>(std::ceil(box.br().x * fx));
    const int y1 = static_cast<int>(std::ceil(box.br().y * fy));
    box = cv::Rect(cv::Point(x0, y0), cv::Point(x1, y1)) & whole;
    in_characters(box).setTo(255);
  }
  cv::threshold(grey, page.ink, page.threshold, 255, cv::THRESH_BINARY_INV);
  page.ink &= in_characters;
  grey.setTo(255, ~in_characters);
  page.ink_grey = grey;
  page.stroke_width_px *= fx;
  page.edge_blur_px *= fx;
  return page;
}

}  // namespace

Page preparePage(const cv::Mat& image, const DecomposeParams& params) {
  const double scale = preparationScale(image, params);
  if (scale >= 1) return prepareAtOwnScale(image, params);
  cv::Mat small;
  cv::resize(image, small, cv::Size(), scale, scale, cv::INTER_AREA);
  checkDeadline(params, "scaling the page down");
  return atInputSize(prepareAtOwnScale(small, params), image.size());
}

}  // namespace shufa::decompose
