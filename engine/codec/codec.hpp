// Image files in and out, through libpng, libjpeg, libtiff and libwebp themselves: the same
// pixels as cv::imdecode(IMREAD_UNCHANGED) and cv::imencode give (tests/codec checks them
// against OpenCV), without OpenCV's imgcodecs, whose 139 shared libraries (GDAL, GDCM) cost
// every program about 0.1 s to start.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace shufa::codec {

/// An image that cannot be decoded or encoded; the message says why in one line.
class CodecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An image larger than the caller allows; the message gives both sizes.
class ImageTooLarge : public CodecError {
 public:
  using CodecError::CodecError;
};

/// A file cut short before its end (a PNG without its IEND chunk, a JPEG without its end
/// marker), refused before any decoder reads it; the message names the format.
class TruncatedImage : public CodecError {
 public:
  using CodecError::CodecError;
};

/// The most pixels decode reads (2^28, about 268 megapixels).
inline constexpr double kMaxPixels = 268435456;

/// The file name extension of an image's format from its first bytes (".png", ".jpg", ".bmp",
/// ".tif", ".webp"); empty for anything else.
std::string extensionOf(const std::vector<unsigned char>& bytes);

/// PNG, JPEG, BMP, TIFF or WebP bytes as cv::imdecode(bytes, IMREAD_UNCHANGED) reads them:
/// 8 bits (16 for a 16-bit PNG), 1 channel, 3 (BGR) or 4 (BGRA). Where it differs from OpenCV:
/// a 16-bit TIFF is read at 8 bits, and an RLE-compressed BMP is refused. Throws CodecError:
/// ImageTooLarge for an image of more than `max_pixels` (at most kMaxPixels), refused from its
/// header and again from the size each decoder reads, before the pixels are allocated (the
/// header first, so a cut oversized file is named as oversized); TruncatedImage for a cut
/// PNG or JPEG.
cv::Mat decode(const std::vector<unsigned char>& bytes, double max_pixels = kMaxPixels);

/// The pixel size a PNG, JPEG, BMP, TIFF or WebP file declares in its header, read without
/// decoding (so that an oversized image is refused before its pixels are allocated); nothing
/// for other bytes.
std::optional<cv::Size2d> headerSize(const std::vector<unsigned char>& bytes);

/// How a PNG is written. The defaults favour speed, as a server's answers need.
struct PngOptions {
  int compression_level = 1;  ///< zlib's 0-9.
  bool run_length = false;    ///< zlib's Z_RLE strategy (masks: long runs of one value).
  bool bilevel = false;       ///< One bit per pixel: any non-zero 8-bit gray value is white.
  /// Every row filtered by its left neighbour (fast, OpenCV's default), else libpng's own
  /// adaptive choice.
  bool sub_filter = true;
};

/// An 8- or 16-bit image of 1, 3 (BGR) or 4 (BGRA) channels as a PNG. Throws CodecError.
std::vector<unsigned char> encodePng(const cv::Mat& image, const PngOptions& options = {});

/// An 8-bit image of 1, 3 (BGR) or 4 (BGRA; alpha dropped) channels as a baseline JPEG of
/// `quality` (1-100), as cv::imencode(".jpg") writes it. Throws CodecError.
std::vector<unsigned char> encodeJpeg(const cv::Mat& image, int quality = 95);

/// Writes `bytes` to `file`; throws CodecError naming the file.
void writeFile(const std::filesystem::path& file, const std::vector<unsigned char>& bytes);

/// encodePng to `file`; throws CodecError naming the file.
void writePng(const std::filesystem::path& file, const cv::Mat& image,
              const PngOptions& options = {});

}  // namespace shufa::codec
