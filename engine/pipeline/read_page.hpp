// The whole reading of an image, as every caller runs it: decomposition, stroke order, and
// each stroke's type. The server's upload, the CLI and the benchmarks call this one function.
#pragma once

#include <nlohmann/json.hpp>

#include <map>
#include <string>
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

/// Milliseconds each stage of a reading took, for benchmarks (readPage and encodeReading add
/// theirs; decoding is the caller's).
struct StageTimes {
  double decode_ms = 0, decompose_ms = 0, order_ms = 0, classify_ms = 0, encode_ms = 0;
};

/// decomposePage, then each character ordered and classified. Throws DecomposeError as
/// decomposePage does, also when params.deadline passes between characters.
PageReading readPage(const cv::Mat& image, const decompose::DecomposeParams& params,
                     const ReadingModels& models, StageTimes* times = nullptr);

/// A reading as the server stores it: result.json's document (with "method", "order",
/// "params", "model", and each first-character stroke's classifier "features") and its
/// files (one-bit mask PNGs, binary.png, overlay.png), by file name.
struct EncodedReading {
  nlohmann::json document;
  std::map<std::string, std::vector<unsigned char>> files;
};

/// Encodes `reading` of `image` (read with `params`; `model_id` names the classifier).
/// Throws DecomposeError when params.deadline passes.
EncodedReading encodeReading(const cv::Mat& image, const PageReading& reading,
                             const decompose::DecomposeParams& params, const std::string& model_id,
                             StageTimes* times = nullptr);

}  // namespace shufa::pipeline
