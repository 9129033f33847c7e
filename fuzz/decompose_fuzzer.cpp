// An upload's path through the engine (server/routes_characters.cpp, shufa decompose):
// the bytes decoded, every character decomposed, its strokes ordered by the shipped model,
// their classifier features, the overlay and result.json. Inputs are bounded (a 256 x 256
// image at most) so that one run stays in milliseconds.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "decompose/decompose.hpp"
#include "learn/classify.hpp"
#include "order/order.hpp"
#include "pipeline/read_page.hpp"
#include "pipeline/result_json.hpp"

using namespace shufa;

namespace {

const order::StrokeOrderModel& orderModel() {
  static const order::StrokeOrderModel model =
      order::StrokeOrderModel::load(order::defaultModelPath());
  return model;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  (void)orderModel();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 256 * 1024) return 0;
  decompose::DecomposeParams params;
  params.page.max_input_megapixels = 256.0 * 256.0 / 1e6;
  const std::vector<unsigned char> bytes(data, data + size);
  cv::Mat image;
  try {
    image = decompose::decodeImage(bytes, params);
  } catch (const decompose::DecomposeError&) {
    return 0;
  }
  decompose::PageDecomposition page;
  try {
    page = pipeline::readPage(image, params, {&orderModel(), nullptr}).page;
  } catch (const decompose::DecomposeError&) {
    return 0;
  }
  for (auto& character : page.characters) {
    for (const auto& stroke : character.strokes) (void)learn::strokeFeatures(stroke);
  }
  (void)decompose::renderOverlay(image, page.characters);
  (void)pipeline::pageJson(page, {}, [](const std::string& name) { return name; }).dump();
  return 0;
}
