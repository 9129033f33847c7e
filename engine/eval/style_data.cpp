#include "eval/style_data.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <map>

#include "core/polyline.hpp"
#include "math/parallel.hpp"

namespace shufa::eval {
namespace {

struct Sum {
  std::vector<cv::Point2d> points = std::vector<cv::Point2d>(15);
  std::vector<double> width = std::vector<double>(15, 0);
  long count = 0;
};

/// One Sum per stroke of the character, by type, in stroke order.
std::vector<std::pair<std::string, Sum>> strokeSums(const corpus::GroundTruth& truth) {
  std::vector<std::pair<std::string, Sum>> sums;
  const cv::Rect ink = cv::boundingRect(truth.outline_image < 128);
  const double extent = std::max(ink.width, ink.height);
  if (extent <= 0 || truth.type_names.size() != truth.medians.size()) return sums;
  for (size_t s = 0; s < truth.medians.size(); ++s) {
    if (truth.medians[s].size() < 2) continue;
    cv::Mat distance;
    cv::distanceTransform(truth.stroke_masks[s], distance, cv::DIST_L2, 3);
    const auto points = core::resampleEquidistant(truth.medians[s], 15);
    Sum& sum = sums.emplace_back(truth.type_names[s], Sum{}).second;
    for (int i = 0; i < 15; ++i) {
      sum.points[i] += (points[i] - points[0]) / extent;
      const cv::Point q(std::clamp<int>(std::lround(points[i].x), 0, distance.cols - 1),
                        std::clamp<int>(std::lround(points[i].y), 0, distance.rows - 1));
      sum.width[i] += 2 * distance.at<float>(q) / extent;
    }
    ++sum.count;
  }
  return sums;
}

}  // namespace

style::Style meanCorpusStyle(const corpus::Corpus& corpus, int top_n, int threads) {
  const auto characters = corpus.topCharacters(top_n);
  std::vector<std::vector<std::pair<std::string, Sum>>> per(characters.size());
  math::parallelFor(characters.size(), threads,
                    [&](size_t i) { per[i] = strokeSums(corpus.render(characters[i])); });
  // Added up in character order, so the style does not depend on the thread count.
  std::map<std::string, Sum> sums;
  for (const auto& character : per) {
    for (const auto& [type, sum] : character) {
      Sum& into = sums[type];
      for (int k = 0; k < 15; ++k) {
        into.points[k] += sum.points[k];
        into.width[k] += sum.width[k];
      }
      into.count += sum.count;
    }
  }

  style::Style style;
  style.name = "kai-mean";
  style.description = "The mean Kai stroke of each type: ground-truth medians of the " +
                      std::to_string(characters.size()) +
                      " most frequent characters (hanzi-writer-data), averaged point by point.";
  for (const auto& [type, sum] : sums) {
    style::StyleStroke stroke;
    for (int k = 0; k < 15; ++k) {
      stroke.points.push_back(sum.points[k] / static_cast<double>(sum.count));
      stroke.width.push_back(sum.width[k] / static_cast<double>(sum.count));
    }
    stroke.source = "corpus mean of " + std::to_string(sum.count) + " medians";
    style.strokes[type] = std::move(stroke);
  }
  return style;
}

style::Style derivedStyle(const style::Style& base, const std::string& name, double shear_rad,
                          double x_stretch, double width_factor) {
  style::Style style = base;
  style.name = name;
  char text[200];
  std::snprintf(text, sizeof text,
                "Derived from %s: sheared %.0f degrees, %.2f times as wide, pen %.2f times as "
                "broad.",
                base.name.c_str(), shear_rad * 180 / M_PI, x_stretch, width_factor);
  style.description = text;
  for (auto& [type, stroke] : style.strokes) {
    for (auto& p : stroke.points) p = {(p.x + p.y * std::tan(shear_rad)) * x_stretch, p.y};
    for (auto& w : stroke.width) w = std::min(1.0, w * width_factor);
    stroke.source = "derived from " + base.name + " (" + stroke.source + ")";
  }
  return style;
}

}  // namespace shufa::eval
