// The format of an image file from its first bytes, and the files written.
#include "codec/codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>

#include "codec/formats.hpp"

namespace shufa::codec {
namespace {

bool startsWith(const std::vector<unsigned char>& b, std::initializer_list<unsigned char> head) {
  return b.size() >= head.size() && std::equal(head.begin(), head.end(), b.begin());
}

bool isPng(const std::vector<unsigned char>& b) {
  return startsWith(b, {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'});
}
bool isJpeg(const std::vector<unsigned char>& b) { return startsWith(b, {0xFF, 0xD8, 0xFF}); }
bool isBmp(const std::vector<unsigned char>& b) { return startsWith(b, {'B', 'M'}); }
bool isTiff(const std::vector<unsigned char>& b) {
  return startsWith(b, {'I', 'I', 42, 0}) || startsWith(b, {'M', 'M', 0, 42});
}
bool isWebp(const std::vector<unsigned char>& b) {
  return b.size() >= 12 && startsWith(b, {'R', 'I', 'F', 'F'}) &&
         std::equal(b.begin() + 8, b.begin() + 12, "WEBP");
}

uint32_t bigEndian(const unsigned char* p, int bytes) {
  uint32_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | p[i];
  return value;
}

uint32_t littleEndian(const unsigned char* p, int bytes) {
  uint32_t value = 0;
  for (int i = bytes - 1; i >= 0; --i) value = (value << 8) | p[i];
  return value;
}

std::optional<cv::Size2d> jpegSize(const std::vector<unsigned char>& b) {
  size_t i = 2;
  while (i + 9 < b.size()) {
    if (b[i] != 0xFF) return std::nullopt;
    const unsigned char marker = b[i + 1];
    if (marker == 0xFF) {
      ++i;
      continue;
    }
    const bool is_frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (is_frame) return cv::Size2d(bigEndian(&b[i + 7], 2), bigEndian(&b[i + 5], 2));
    i += 2 + bigEndian(&b[i + 2], 2);
  }
  return std::nullopt;
}

// A cut upload named as such: libpng and libjpeg would read what is there, or fail with
// their own less telling words.
void checkComplete(const std::vector<unsigned char>& b) {
  if (isPng(b)) {
    size_t at = 8;
    while (true) {
      if (at + 12 > b.size()) throw TruncatedImage("truncated PNG (no IEND chunk)");
      const size_t length = bigEndian(&b[at], 4);
      const bool is_end = std::equal(&b[at + 4], &b[at + 8], "IEND");
      if (length > b.size() - at - 12)
        throw TruncatedImage("truncated PNG (chunk runs past the end)");
      if (is_end) return;
      at += 12 + length;
    }
  }
  if (isJpeg(b)) {
    for (size_t i = b.size() - 1; i >= 3; --i) {
      if (b[i - 1] == 0xFF && b[i] == 0xD9) return;
    }
    throw TruncatedImage("truncated JPEG (no end-of-image marker)");
  }
}

}  // namespace

std::string extensionOf(const std::vector<unsigned char>& b) {
  if (isPng(b)) return ".png";
  if (isJpeg(b)) return ".jpg";
  if (isBmp(b)) return ".bmp";
  if (isTiff(b)) return ".tif";
  if (isWebp(b)) return ".webp";
  return "";
}

std::optional<cv::Size2d> headerSize(const std::vector<unsigned char>& b) {
  if (isPng(b)) {
    if (b.size() < 24) return std::nullopt;
    return cv::Size2d(bigEndian(&b[16], 4), bigEndian(&b[20], 4));
  }
  if (isJpeg(b)) return jpegSize(b);
  if (isBmp(b)) {
    if (b.size() < 26) return std::nullopt;
    if (littleEndian(&b[14], 4) == 12)
      return cv::Size2d(littleEndian(&b[18], 2), littleEndian(&b[20], 2));
    const auto width = static_cast<int32_t>(littleEndian(&b[18], 4));
    const auto height = static_cast<int32_t>(littleEndian(&b[22], 4));
    return cv::Size2d(std::abs(static_cast<double>(width)), std::abs(static_cast<double>(height)));
  }
  if (isTiff(b)) {
    if (const auto size = detail::tiffSize(b)) return cv::Size2d(*size);
    return std::nullopt;
  }
  if (isWebp(b)) {
    if (const auto size = detail::webpSize(b)) return cv::Size2d(*size);
  }
  return std::nullopt;
}

namespace detail {

void checkPixels(double width, double height, double max_pixels) {
  const double pixels = width * height;
  if (pixels <= max_pixels) return;
  char message[160];
  std::snprintf(message, sizeof message,
                "image is %.0f x %.0f (%g megapixels); the limit is %g megapixels", width, height,
                pixels / 1e6, max_pixels / 1e6);
  throw ImageTooLarge(message);
}

}  // namespace detail

cv::Mat decode(const std::vector<unsigned char>& bytes, double max_pixels) {
  // Checked again by each decoder on the size it reads itself: a header this walk cannot
  // read (a JPEG whose segments are damaged) may still be read by the library.
  max_pixels = std::min(max_pixels, kMaxPixels);
  if (const auto size = headerSize(bytes))
    detail::checkPixels(size->width, size->height, max_pixels);
  checkComplete(bytes);
  if (isPng(bytes)) return detail::decodePng(bytes, max_pixels);
  if (isJpeg(bytes)) return detail::decodeJpeg(bytes, max_pixels);
  if (isBmp(bytes)) return detail::decodeBmp(bytes, max_pixels);
  if (isTiff(bytes)) return detail::decodeTiff(bytes, max_pixels);
  if (isWebp(bytes)) return detail::decodeWebp(bytes, max_pixels);
  throw CodecError("not a PNG, JPEG, BMP, TIFF or WebP image");
}

std::vector<unsigned char> encodePng(const cv::Mat& image, const PngOptions& options) {
  return detail::encodePngBytes(image, options);
}

std::vector<unsigned char> encodeJpeg(const cv::Mat& image, int quality) {
  return detail::encodeJpegBytes(image, quality);
}

void writeFile(const std::filesystem::path& file, const std::vector<unsigned char>& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out.flush()) throw CodecError("cannot write " + file.string());
}

void writePng(const std::filesystem::path& file, const cv::Mat& image, const PngOptions& options) {
  std::vector<unsigned char> bytes;
  try {
    bytes = encodePng(image, options);
  } catch (const CodecError& error) {
    throw CodecError("cannot write " + file.string() + ": " + error.what());
  }
  writeFile(file, bytes);
}

}  // namespace shufa::codec
