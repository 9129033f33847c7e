#include "pipeline.hpp"

#include "control/input.hpp"
#include "decompose/decompose.hpp"
#include "learn/classify.hpp"
#include "order/order.hpp"

namespace shufa::cli {

std::vector<control::CharacterInput> charactersFromImage(const std::string& image_path,
                                                         const std::string& classifier_path,
                                                         cv::Size* input_size) {
  decompose::DecomposeParams params;
  const cv::Mat image = decompose::loadImage(image_path, params);
  if (input_size) *input_size = image.size();
  decompose::PageDecomposition page = decompose::decomposePage(image, params);
  const auto order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  const auto classifier = learn::StrokeClassifier::load(classifier_path);
  std::vector<std::vector<learn::Prediction>> predictions;
  for (auto& character : page.characters) {
    order::orderStrokes(character, &order_model);
    predictions.push_back(learn::classifyStrokes(character, classifier));
  }
  return control::charactersOf(page, predictions);
}

}  // namespace shufa::cli
