// One decoder and encoder per file format, behind codec.hpp's decode and encode.
#pragma once

#include <optional>
#include <vector>

#include "codec/codec.hpp"

namespace shufa::codec::detail {

cv::Mat decodePng(const std::vector<unsigned char>& bytes, double max_pixels);
cv::Mat decodeJpeg(const std::vector<unsigned char>& bytes, double max_pixels);
cv::Mat decodeBmp(const std::vector<unsigned char>& bytes, double max_pixels);
cv::Mat decodeTiff(const std::vector<unsigned char>& bytes, double max_pixels);
cv::Mat decodeWebp(const std::vector<unsigned char>& bytes, double max_pixels);

/// Throws CodecError when width x height is over max_pixels, before the pixels are allocated.
void checkPixels(double width, double height, double max_pixels);

std::optional<cv::Size> tiffSize(const std::vector<unsigned char>& bytes);
std::optional<cv::Size> webpSize(const std::vector<unsigned char>& bytes);

std::vector<unsigned char> encodePngBytes(const cv::Mat& image, const PngOptions& options);
std::vector<unsigned char> encodeJpegBytes(const cv::Mat& image, int quality);

}  // namespace shufa::codec::detail
