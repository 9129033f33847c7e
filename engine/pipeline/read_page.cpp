#include "pipeline/read_page.hpp"

#include <chrono>
#include <stdexcept>

#include "codec/codec.hpp"
#include "decompose/params.hpp"
#include "pipeline/result_json.hpp"

namespace shufa::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// A 0/255 mask as a one-bit PNG, deflated fast as runs: an eighth of the bytes to deflate,
/// about a third of the default's size, decoded as 0/255.
std::vector<unsigned char> maskPngBytes(const cv::Mat& mask) {
  codec::PngOptions options;
  options.bilevel = true;
  options.run_length = true;
  options.sub_filter = false;
  return codec::encodePng(mask, options);
}

}  // namespace

PageReading readPage(const cv::Mat& image, const decompose::DecomposeParams& params,
                     const ReadingModels& models, StageTimes* times) {
  PageReading reading;
  auto start = Clock::now();
  reading.page = decompose::decomposePage(image, params);
  if (times) times->decompose_ms += msSince(start);
  for (auto& character : reading.page.characters) {
    decompose::checkDeadline(params, "ordering and naming the strokes");
    start = Clock::now();
    order::orderStrokes(character, models.order);
    if (times) times->order_ms += msSince(start);
    start = Clock::now();
    if (models.classifier)
      reading.predictions.push_back(learn::classifyStrokes(character, *models.classifier));
    if (times) times->classify_ms += msSince(start);
  }
  return reading;
}

EncodedReading encodeReading(const cv::Mat& image, const PageReading& reading,
                             const decompose::DecomposeParams& params, const std::string& model_id,
                             StageTimes* times) {
  const auto start = Clock::now();
  const decompose::PageDecomposition& page = reading.page;
  EncodedReading encoded;
  std::vector<std::vector<double>> first_features;
  for (size_t c = 0; c < page.characters.size(); ++c) {
    decompose::checkDeadline(params, "encoding the strokes");
    const auto& character = page.characters[c];
    for (size_t s = 0; s < character.strokes.size(); ++s) {
      encoded.files[maskFileName(characterPrefix(c), s)] =
          maskPngBytes(character.strokes[s].mask_input);
      if (c == 0) first_features.push_back(learn::strokeFeatures(character.strokes[s]));
    }
  }
  decompose::checkDeadline(params, "drawing the overlay");
  encoded.files["binary.png"] = maskPngBytes(page.page.ink);
  encoded.files["overlay.png"] = codec::encodePng(decompose::renderOverlay(image, page.characters));
  nlohmann::json& document = encoded.document;
  document = pageJson(page, reading.predictions, [](const std::string& name) { return name; });
  document["method"] = decompose::methodName(params.method);
  document["order"] = "model";
  document["params"] = decompose::changedParamsJson(params);
  document["model"] = model_id;
  // The classifier's features, kept so that teacher labels become training data.
  for (size_t s = 0; s < document["strokes"].size() && s < first_features.size(); ++s)
    document["strokes"][s]["features"] = first_features[s];
  if (times) times->encode_ms += msSince(start);
  return encoded;
}

}  // namespace shufa::pipeline
