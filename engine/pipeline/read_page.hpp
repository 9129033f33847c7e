// The whole reading of an image, as every caller runs it: decomposition, stroke order, and
// each stroke's type. The server's upload, the CLI and the benchmarks call this one function.
#pragma once

#include <vector>

#include "decompose/decompose.hpp"
#include "learn/classify.hpp"
#include "order/order.hpp"

namespace shufa::pipeline {

/// The models a reading uses; a null one is skipped (reading order, no types).
struct ReadingModels {
  const order::StrokeOrderModel* order = nullptr;
  const learn::StrokeClassifier* classifier = nullptr;
};

/// Every character of the page with its strokes ordered, and each stroke's prediction
/// (`predictions[c][s]`; empty without a classifier).
struct PageReading {
  decompose::PageDecomposition page;
  std::vector<std::vector<learn::Prediction>> predictions;
};

/// decomposePage, then each character ordered and classified. Throws DecomposeError as
/// decomposePage does, also when params.deadline passes between characters.
PageReading readPage(const cv::Mat& image, const decompose::DecomposeParams& params,
                     const ReadingModels& models);

}  // namespace shufa::pipeline
