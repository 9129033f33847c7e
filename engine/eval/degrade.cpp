// Degraded pages for the benchmark; see degrade.hpp.
#include "eval/degrade.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "codec/codec.hpp"

namespace shufa::eval {
namespace {

bool has(const std::vector<std::string>& names, const char* name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

/// A field of smooth random variation in [-1, 1], like paper fibre or cloudy lighting.
cv::Mat smoothNoise(cv::Size size, int cells, std::mt19937_64& random) {
  cv::Mat coarse(cells, cells, CV_32F);
  std::uniform_real_distribution<float> jitter(-1, 1);
  for (int i = 0; i < coarse.rows * coarse.cols; ++i) coarse.at<float>(i) = jitter(random);
  cv::Mat fine;
  cv::resize(coarse, fine, size, 0, 0, cv::INTER_CUBIC);
  return fine;
}

/// A 田字格 in red or a 米字格 in grey: solid border, dashed inner lines.
void drawGrid(cv::Mat& page, cv::Rect cell, std::mt19937_64& random) {
  const bool red = random() % 2 == 0;
  const cv::Scalar colour = red ? cv::Scalar(60, 60, 215) : cv::Scalar(95, 95, 95);
  cv::rectangle(page, cell, colour, 3, cv::LINE_AA);
  const cv::Point2d tl = cell.tl(), br = cell.br(), mid = (tl + br) / 2;
  std::vector<std::pair<cv::Point2d, cv::Point2d>> inner = {{{mid.x, tl.y}, {mid.x, br.y}},
                                                            {{tl.x, mid.y}, {br.x, mid.y}}};
  if (!red) inner.insert(inner.end(), {{tl, br}, {{br.x, tl.y}, {tl.x, br.y}}});
  constexpr double kDash = 10, kGap = 7;
  for (const auto& [from, to] : inner) {
    const double length = cv::norm(to - from);
    const cv::Point2d step = (to - from) / length;
    for (double at = 0; at < length; at += kDash + kGap) {
      const cv::Point2d a = from + step * at, b = from + step * std::min(length, at + kDash);
      cv::line(page, a, b, colour, 2, cv::LINE_AA);
    }
  }
}

}  // namespace

const std::vector<std::string>& degradationNames() {
  static const std::vector<std::string> names = {"grid", "texture", "lighting", "rotate",
                                                 "blur", "noise",   "jpeg"};
  return names;
}

const std::vector<std::string>& degradedInputSets() {
  static const std::vector<std::string> sets = [] {
    std::vector<std::string> all = {"page"};
    for (const auto& name : degradationNames()) all.push_back(name);
    all.push_back("combined");
    return all;
  }();
  return sets;
}

std::vector<std::string> degradationsOf(const std::string& input_set) {
  if (input_set == "page") return {};
  if (input_set == "combined") return degradationNames();
  if (has(degradationNames(), input_set.c_str())) return {input_set};
  throw std::invalid_argument("unknown degraded input set '" + input_set + "'");
}

DegradedPage degradePage(const corpus::GroundTruth& truth,
                         const std::vector<std::string>& degradations, std::uint64_t seed,
                         int canvas_px) {
  const cv::Mat& glyph = truth.outline_image;
  if (glyph.empty() || glyph.cols >= canvas_px || glyph.rows >= canvas_px) {
    throw std::invalid_argument("degradePage: the glyph must be smaller than the page");
  }
  for (const auto& name : degradations) {
    if (!has(degradationNames(), name.c_str())) {
      throw std::invalid_argument("unknown degradation '" + name + "'");
    }
  }
  std::mt19937_64 random(seed);
  cv::RNG pixel_random(seed * 0x9E3779B97F4A7C15ull + 1);  // cv::randn would use a shared state
  std::uniform_int_distribution<int> place_x(0, canvas_px - glyph.cols),
      place_y(0, canvas_px - glyph.rows);
  // A rotated photo shows the page beyond the frame: the page is made larger by an overscan
  // (at 6 degrees the frame's corners reach 5% of a side beyond it) and the frame cut out of
  // it after turning. Reflecting the frame's own content at its edge instead would mirror
  // grid lines into V-shaped wedges that no photo has.
  const int overscan =
      has(degradations, "rotate") ? static_cast<int>(std::ceil(0.06 * canvas_px)) : 0;
  const int sheet_px = canvas_px + 2 * overscan;
  const cv::Rect frame(overscan, overscan, canvas_px, canvas_px);
  const cv::Rect where(place_x(random) + overscan, place_y(random) + overscan, glyph.cols,
                       glyph.rows);

  DegradedPage page;
  cv::Mat paper(sheet_px, sheet_px, CV_32FC3, cv::Scalar::all(255));
  if (has(degradations, "texture")) {
    const cv::Mat fibre = smoothNoise(paper.size(), 24, random);
    cv::Mat grain(paper.size(), CV_32F);
    pixel_random.fill(grain, cv::RNG::NORMAL, 0, 5);
    std::vector<cv::Mat> channels(3);
    const double tint[3] = {205, 228, 240};  // cream paper, BGR
    for (int c = 0; c < 3; ++c) channels[c] = tint[c] + 10 * fibre + grain;
    cv::merge(channels, paper);
  }
  if (has(degradations, "grid")) {
    const int pad = std::max(4, glyph.cols / 12);
    cv::Rect cell = where - cv::Point(pad, pad) + cv::Size(2 * pad, 2 * pad);
    drawGrid(paper, cell & cv::Rect(frame.tl() + cv::Point(1, 1), frame.size() - cv::Size(2, 2)),
             random);
  }
  // Ink darkens whatever lies under it.
  cv::Mat ink_f;
  glyph.convertTo(ink_f, CV_32F, 1.0 / 255);
  cv::Mat ink_cover(paper.size(), CV_32F, cv::Scalar(1));
  ink_f.copyTo(ink_cover(where));
  cv::Mat cover3;
  cv::merge(std::vector<cv::Mat>{ink_cover, ink_cover, ink_cover}, cover3);
  cv::Mat image = paper.mul(cover3) + (cv::Scalar::all(1) - cover3) * 25.0;
  for (const cv::Mat& mask : truth.stroke_masks) {
    cv::Mat placed = cv::Mat::zeros(sheet_px, sheet_px, CV_8U);
    mask.copyTo(placed(where));
    page.stroke_masks.push_back(placed);
  }

  if (has(degradations, "lighting")) {
    // A gradient across the page and a soft shadow edge, down to 45% brightness.
    std::uniform_real_distribution<double> angle(0, 2 * CV_PI);
    const double a = angle(random), b = angle(random);
    cv::Mat light(paper.size(), CV_32F);
    for (int y = 0; y < sheet_px; ++y) {
      for (int x = 0; x < sheet_px; ++x) {
        // Centred on the frame, scaled by its side: the overscan only extends the field.
        const double dx = x - sheet_px / 2.0, dy = y - sheet_px / 2.0;
        const double u = (dx * std::cos(a) + dy * std::sin(a)) / canvas_px;
        const double v = (dx * std::cos(b) + dy * std::sin(b)) / canvas_px;
        const double shadow = 1 - 0.3 / (1 + std::exp(-v * 25));
        light.at<float>(y, x) = static_cast<float>((0.8 + 0.35 * u) * shadow);
      }
    }
    cv::Mat light3;
    cv::merge(std::vector<cv::Mat>{light, light, light}, light3);
    image = image.mul(light3);
  }
  if (has(degradations, "rotate")) {
    std::uniform_real_distribution<double> degrees(2, 6);
    const double angle = degrees(random) * (random() % 2 ? 1 : -1);
    const cv::Mat turn =
        cv::getRotationMatrix2D(cv::Point2f(sheet_px / 2.f, sheet_px / 2.f), angle, 1.0);
    // The overscan covers the frame's corners; reflection only fills the sheet's own.
    cv::warpAffine(image, image, turn, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    for (cv::Mat& mask : page.stroke_masks) {
      cv::warpAffine(mask, mask, turn, mask.size(), cv::INTER_LINEAR);
      cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    }
  }
  image = image(frame).clone();
  for (cv::Mat& mask : page.stroke_masks) mask = mask(frame).clone();
  if (has(degradations, "blur")) {
    std::uniform_real_distribution<double> sigma(1.2, 2.0);
    const double s = sigma(random);
    cv::GaussianBlur(image, image, cv::Size(), s, s);
  }
  if (has(degradations, "noise")) {
    cv::Mat noise(image.size(), image.type());
    pixel_random.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(12));
    image += noise;
  }
  image.convertTo(page.image, CV_8UC3);
  if (has(degradations, "jpeg")) {
    page.image = codec::decode(codec::encodeJpeg(page.image, 35));
  }
  return page;
}

}  // namespace shufa::eval
