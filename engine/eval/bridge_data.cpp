#include "eval/bridge_data.hpp"

#include <array>
#include <cmath>
#include <optional>

#include "decompose/steps.hpp"
#include "math/parallel.hpp"
#include "order/order.hpp"

namespace shufa::eval {
namespace {

/// The strokes covering an input pixel; nothing when it is paper.
std::optional<std::vector<int>> strokesAt(const std::vector<cv::Mat>& masks, cv::Point2d p) {
  const cv::Point q(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  std::vector<int> covering;
  for (size_t k = 0; k < masks.size(); ++k) {
    const cv::Mat& mask = masks[k];
    if (q.x >= 0 && q.y >= 0 && q.x < mask.cols && q.y < mask.rows && mask.at<uchar>(q) != 0) {
      covering.push_back(static_cast<int>(k));
    }
  }
  if (covering.empty()) return std::nullopt;
  return covering;
}

}  // namespace

int separatesStrokes(const std::vector<cv::Mat>& stroke_masks, cv::Point2d a, cv::Point2d b) {
  const double length = cv::norm(b - a);
  if (length < 1) return -1;
  const cv::Point2d normal(-(b - a).y / length, (b - a).x / length);
  int differ = 0, same = 0;
  for (double along : {0.3, 0.5, 0.7}) {
    for (double beside_px : {2.0, 3.0}) {
      const cv::Point2d m = a + (b - a) * along;
      const auto one = strokesAt(stroke_masks, m + normal * beside_px);
      const auto other = strokesAt(stroke_masks, m - normal * beside_px);
      if (!one || !other) continue;
      (*one != *other ? differ : same) += 1;
    }
  }
  if (differ + same == 0) return -1;
  return differ > same ? 1 : 0;
}

std::vector<decompose::BridgeExample> bridgeExamples(const corpus::Corpus& corpus, int top_n,
                                                     int folds, int threads,
                                                     const decompose::DecomposeParams& params) {
  const std::vector<std::string> characters = corpus.topCharacters(top_n);
  std::vector<std::vector<decompose::BridgeExample>> found(characters.size());
  math::parallelFor(characters.size(), threads, [&](size_t i) {
    corpus::GroundTruth truth;
    try {
      truth = corpus.render(characters[i], 160);
    } catch (const corpus::CorpusError&) {
      return;
    }
    const int fold = core::foldOf(characters[i], folds);
    for (const cv::Mat* image : {&truth.outline_image, &truth.font_image}) {
      if (image->empty()) continue;
      try {
        // The first steps of decompose(), up to the bridges.
        const decompose::Page page = decompose::preparePage(*image, params);
        const decompose::WorkingFrame frame =
            decompose::toWorkingFrame(page.ink_grey, page.ink, page.threshold, params);
        const auto contours = decompose::extractContours(frame.binary);
        const auto corners =
            decompose::numberCrossCorners(decompose::findConcaveCorners(contours, params));
        for (const auto& candidate :
             decompose::bridgeCandidates(corners, contours, frame.binary, params)) {
          const int label =
              separatesStrokes(truth.stroke_masks, frame.transform.toInput(candidate.first_point),
                               frame.transform.toInput(candidate.second_point));
          if (label < 0) continue;
          found[i].push_back({candidate.features, label, fold});
        }
      } catch (const decompose::DecomposeError&) {
        continue;
      }
    }
  });
  std::vector<decompose::BridgeExample> examples;
  for (auto& some : found) examples.insert(examples.end(), some.begin(), some.end());
  return examples;
}

}  // namespace shufa::eval
