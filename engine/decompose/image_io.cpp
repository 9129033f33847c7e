// Images read for decomposition: engine/codec's decoding under the page's pixel limit, in
// the decomposition's error type, then brought to 8 bits.
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <iterator>

#include "codec/codec.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {

cv::Mat decodeImage(const std::vector<unsigned char>& bytes, const DecomposeParams& params) {
  if (bytes.empty()) throw DecomposeError("image is empty (0 bytes)");
  cv::Mat image;
  try {
    image = codec::decode(bytes, params.page.max_input_megapixels * 1e6);
  } catch (const codec::ImageTooLarge& error) {
    throw DecomposeError(error.what());
  } catch (const codec::TruncatedImage& error) {
    throw DecomposeError(error.what());
  } catch (const codec::CodecError& error) {
    throw DecomposeError(std::string("not a decodable image (PNG, JPEG, BMP, TIFF or WebP "
                                     "expected): ") +
                         error.what());
  }
  return toEightBit(image);
}

cv::Mat loadImage(const std::filesystem::path& path, const DecomposeParams& params) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw DecomposeError(path.string() + ": is a directory, not an image");
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) throw DecomposeError(path.string() + ": cannot be read");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(file)),
                                   std::istreambuf_iterator<char>());
  try {
    return decodeImage(bytes, params);
  } catch (const DecomposeError& e) {
    throw DecomposeError(path.string() + ": " + e.what());
  }
}

cv::Mat toEightBit(const cv::Mat& image) {
  cv::Mat eight_bit;
  if (image.depth() == CV_8U) {
    eight_bit = image;
  } else if (image.depth() == CV_16U) {
    image.convertTo(eight_bit, CV_8U, 1.0 / 257);
  } else {
    cv::Mat normalized;
    cv::normalize(image, normalized, 0, 255, cv::NORM_MINMAX, CV_8U);
    eight_bit = normalized;
  }
  switch (eight_bit.channels()) {
    case 1:
    case 3:
      return eight_bit;  // nothing downstream writes into it
    case 4: {
      // Transparent pixels are paper: composite over white.
      cv::Mat bgr, alpha, bgr_f, alpha_f;
      cv::cvtColor(eight_bit, bgr, cv::COLOR_BGRA2BGR);
      cv::extractChannel(eight_bit, alpha, 3);
      bgr.convertTo(bgr_f, CV_32FC3);
      alpha.convertTo(alpha_f, CV_32F, 1.0 / 255);
      cv::Mat alpha3;
      cv::merge(std::vector<cv::Mat>{alpha_f, alpha_f, alpha_f}, alpha3);
      cv::Mat composite = bgr_f.mul(alpha3) + (cv::Scalar::all(1.0) - alpha3) * 255.0;
      composite.convertTo(bgr, CV_8UC3);
      return bgr;
    }
    default:
      throw DecomposeError("unsupported image with " + std::to_string(eight_bit.channels()) +
                           " channels");
  }
}

cv::Mat toGrey(const cv::Mat& image) {
  const cv::Mat eight_bit = toEightBit(image);
  if (eight_bit.channels() == 1) return eight_bit;
  cv::Mat grey;
  cv::cvtColor(eight_bit, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

}  // namespace shufa::decompose
