// Image decoding with a pixel-count check read from the file header, so that an
// oversized image is refused before its pixels are allocated.
#include <opencv2/imgproc.hpp>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>

#include "codec/codec.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

uint32_t bigEndian(const unsigned char* p, int bytes) {
  uint32_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | p[i];
  return value;
}

bool isPng(const std::vector<unsigned char>& b) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return b.size() >= 8 && std::equal(kSignature, kSignature + 8, b.begin());
}

// A cut upload named as such, before any decoder reads it.
void checkComplete(const std::vector<unsigned char>& b) {
  if (isPng(b)) {
    size_t at = 8;
    while (true) {
      if (at + 12 > b.size()) throw DecomposeError("truncated PNG (no IEND chunk)");
      const size_t length = bigEndian(&b[at], 4);
      const bool is_end = std::equal(&b[at + 4], &b[at + 8], "IEND");
      if (length > b.size() - at - 12)
        throw DecomposeError("truncated PNG (chunk runs past the end)");
      if (is_end) return;
      at += 12 + length;
    }
  }
  if (b.size() >= 2 && b[0] == 0xFF && b[1] == 0xD8) {
    for (size_t i = b.size() - 1; i >= 3; --i) {
      if (b[i - 1] == 0xFF && b[i] == 0xD9) return;
    }
    throw DecomposeError("truncated JPEG (no end-of-image marker)");
  }
}

void checkPixelCount(cv::Size2d size, const DecomposeParams& params) {
  const double megapixels = size.width * size.height / 1e6;
  if (megapixels > params.page.max_input_megapixels) {
    std::ostringstream message;
    message << "image is " << static_cast<long long>(size.width) << " x "
            << static_cast<long long>(size.height) << " (" << megapixels
            << " megapixels); the limit is " << params.page.max_input_megapixels << " megapixels";
    throw DecomposeError(message.str());
  }
}

}  // namespace

cv::Mat decodeImage(const std::vector<unsigned char>& bytes, const DecomposeParams& params) {
  if (bytes.empty()) throw DecomposeError("image is empty (0 bytes)");
  if (const auto header = codec::headerSize(bytes)) checkPixelCount(*header, params);
  checkComplete(bytes);
  cv::Mat image;
  try {
    image = codec::decode(bytes, params.page.max_input_megapixels * 1e6);
  } catch (const codec::ImageTooLarge& error) {
    throw DecomposeError(error.what());
  } catch (const codec::CodecError& error) {
    throw DecomposeError(std::string("not a decodable image (PNG, JPEG, BMP, TIFF or WebP "
                                     "expected): ") +
                         error.what());
  }
  checkPixelCount(image.size(), params);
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
