// Labeled strokes from the corpus for the stroke classifier: the ground-truth medians, and
// the strokes decompose() finds, each labeled with the type of the ground-truth stroke it
// matches (IoU assignment, eval.hpp).
#pragma once

#include <string>
#include <vector>

#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "learn/classify.hpp"

namespace shufa::eval {

struct ClassifyData {
  std::vector<learn::LabeledStroke> medians;     ///< source "median"
  std::vector<learn::LabeledStroke> decomposed;  ///< source "decomposed"
  int characters = 0;                            ///< characters that gave strokes
  int unmatched_strokes = 0;                     ///< decomposed strokes with no truth match
  std::vector<std::string> skipped;              ///< no types, no render, or no decomposition
};

/// Features in the working frame of the character's own decomposition (so that medians and
/// decomposed strokes are measured alike), full cnchar type names. `input` is "outline" or
/// "font" (the image decomposed). Characters are split over `threads`.
ClassifyData classifyData(const corpus::Corpus& corpus, const std::vector<std::string>& characters,
                          const decompose::DecomposeParams& params = {},
                          const std::string& input = "outline", int threads = 1);

}  // namespace shufa::eval
