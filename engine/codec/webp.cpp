// WebP through libwebp: BGR, or BGRA when the file has alpha (as cv::imdecode gives).
#include <webp/decode.h>

#include "codec/formats.hpp"

namespace shufa::codec::detail {

std::optional<cv::Size> webpSize(const std::vector<unsigned char>& bytes) {
  int width = 0, height = 0;
  if (bytes.size() < 12 || !WebPGetInfo(bytes.data(), bytes.size(), &width, &height))
    return std::nullopt;
  return cv::Size(width, height);
}

cv::Mat decodeWebp(const std::vector<unsigned char>& bytes, double max_pixels) {
  WebPBitstreamFeatures features;
  if (WebPGetFeatures(bytes.data(), bytes.size(), &features) != VP8_STATUS_OK)
    throw CodecError("WebP: not a readable WebP");
  checkPixels(features.width, features.height, max_pixels);
  cv::Mat image(features.height, features.width, features.has_alpha ? CV_8UC4 : CV_8UC3);
  const size_t size = image.total() * image.elemSize();
  const int stride = static_cast<int>(image.step);
  const uint8_t* done =
      features.has_alpha ? WebPDecodeBGRAInto(bytes.data(), bytes.size(), image.data, size, stride)
                         : WebPDecodeBGRInto(bytes.data(), bytes.size(), image.data, size, stride);
  if (!done) throw CodecError("WebP: the pixels cannot be read");
  return image;
}

}  // namespace shufa::codec::detail
