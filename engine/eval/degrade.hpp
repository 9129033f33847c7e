// Photographed-looking inputs made from the corpus: the character on a larger page with
// margins, then blur, noise, JPEG, rotation, lighting, a practice grid, paper texture, alone
// or all combined. The ground-truth masks follow every geometric change.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "corpus/corpus.hpp"

namespace shufa::eval {

/// Degradations in the order they are applied: "grid", "texture", "lighting", "rotate",
/// "blur", "noise", "jpeg".
const std::vector<std::string>& degradationNames();

/// Input-set names the benchmark accepts for degraded pages: "page" (placed only), each
/// degradation alone, and "combined" (all of them).
const std::vector<std::string>& degradedInputSets();

/// Degradations making up an input set of degradedInputSets(); throws std::invalid_argument.
std::vector<std::string> degradationsOf(const std::string& input_set);

/// A degraded page and its ground truth, both canvas x canvas pixels.
struct DegradedPage {
  cv::Mat image;                      ///< CV_8UC3 (BGR).
  std::vector<cv::Mat> stroke_masks;  ///< CV_8U 0/255, in the page's frame.
};

/// Puts truth.outline_image (and its masks) at a seeded place on a white page of canvas_px
/// with margins, then applies the degradations. Deterministic for a given seed.
DegradedPage degradePage(const corpus::GroundTruth& truth,
                         const std::vector<std::string>& degradations, std::uint64_t seed,
                         int canvas_px = 480);

}  // namespace shufa::eval
