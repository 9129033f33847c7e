// Training examples for the learned bridge check: every candidate bridge of the top
// characters' outline and font renderings, labelled by the ground-truth strokes.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "corpus/corpus.hpp"
#include "decompose/bridge_trees.hpp"
#include "decompose/decompose.hpp"

namespace shufa::eval {

/// Whether the segment a-b (input pixels) separates two strokes: on most samples beside its
/// middle, the ground-truth strokes covering one side differ from those covering the other
/// (it runs along some stroke's edge; a crossing belongs to both strokes, so its edges
/// count). 1 yes, 0 no, -1 when no sample has ink on both sides.
int separatesStrokes(const std::vector<cv::Mat>& stroke_masks, cv::Point2d a, cv::Point2d b);

/// Candidates (decompose::bridgeCandidates) of the top_n characters, both renderings, each
/// labelled by separatesStrokes and given its character's fold (core::foldOf).
std::vector<decompose::BridgeExample> bridgeExamples(const corpus::Corpus& corpus, int top_n,
                                                     int folds = 5, int threads = 1,
                                                     const decompose::DecomposeParams& params = {});

}  // namespace shufa::eval
