#include "pipeline.hpp"

#include "control/input.hpp"
#include "decompose/decompose.hpp"
#include "order/order.hpp"
#include "pipeline/read_page.hpp"

namespace shufa::cli {

std::vector<control::CharacterInput> charactersFromImage(const std::string& image_path,
                                                         const std::string& classifier_path,
                                                         cv::Size* input_size) {
  decompose::DecomposeParams params;
  const cv::Mat image = decompose::loadImage(image_path, params);
  if (input_size) *input_size = image.size();
  const auto order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  const auto classifier = learn::StrokeClassifier::load(classifier_path);
  const pipeline::PageReading reading =
      pipeline::readPage(image, params, {&order_model, &classifier});
  return control::charactersOf(reading.page, reading.predictions);
}

}  // namespace shufa::cli
