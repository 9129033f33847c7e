// Ground-truth strokes turned into order-model input, and the held-out order benchmark on
// perfectly decomposed strokes (the order model alone, without decomposition errors).
#pragma once

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "corpus/corpus.hpp"
#include "decompose/decompose.hpp"
#include "order/order.hpp"

namespace shufa::eval {

/// The ground-truth strokes as the order model sees decomposed ones: each mask with its
/// scan skeleton, oriented by the same writing-direction rule as decompose().
std::vector<order::StrokeShape> truthShapes(const corpus::GroundTruth& truth,
                                            const decompose::DecomposeParams& params = {});

/// Training examples for the top_n characters (rank order), rendered at size_px.
std::vector<order::OrderExample> orderExamples(const corpus::Corpus& corpus, int top_n,
                                               int size_px = 160, int threads = 1);

/// Examples from the decomposition itself, so that the model learns from strokes as it will
/// see them (ends cut at bridges, not reaching into the stroke they meet): each character
/// whose outline or font rendering decomposes exactly gives its decomposed strokes in
/// ground-truth order. Both renderings keep the character's name, so its fold.
std::vector<order::OrderExample> decomposedOrderExamples(
    const corpus::Corpus& corpus, int top_n, int size_px = 160, int threads = 1,
    const decompose::DecomposeParams& params = {});

/// Orders each example's strokes, presented in a fixed shuffle, with the fold model that
/// never saw it and compares with the ground-truth order: {characters, order_exact_rate,
/// mean_kendall_tau, pair_accuracy, by_stroke_count{...}}; the reading rule beside it as
/// "reading_rule".
nlohmann::json heldOutOrderReport(const std::vector<order::OrderExample>& examples,
                                  const order::StrokeOrderModel& model);

}  // namespace shufa::eval
