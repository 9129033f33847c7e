#include "pipeline/read_page.hpp"


namespace shufa::pipeline {

PageReading readPage(const cv::Mat& image, const decompose::DecomposeParams& params,
                     const ReadingModels& models) {
  PageReading reading;
  reading.page = decompose::decomposePage(image, params);
  for (auto& character : reading.page.characters) {
    decompose::checkDeadline(params, "ordering and naming the strokes");
    order::orderStrokes(character, models.order);
    if (models.classifier)
      reading.predictions.push_back(learn::classifyStrokes(character, *models.classifier));
  }
  return reading;
}

}  // namespace shufa::pipeline
