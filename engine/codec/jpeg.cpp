// JPEG through libjpeg(-turbo), set up as OpenCV 4.6's decoder and encoder set it up, so
// that the pixels and the bytes are the same.
#include <cstdio>
// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

#include <csetjmp>
#include <cstdlib>

#include "codec/formats.hpp"

namespace shufa::codec::detail {
namespace {

struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = "";
};

void onError(j_common_ptr info) {
  auto* error = reinterpret_cast<JpegError*>(info->err);
  info->err->format_message(info, error->message);
  std::longjmp(error->jump, 1);
}

void onMessage(j_common_ptr) {}

/// OpenCV's CMYK (as Adobe writes it, inverted) to BGR, and to grey with its weights.
void cmykRow(const unsigned char* cmyk, unsigned char* out, int width, bool grey) {
  for (int x = 0; x < width; ++x, cmyk += 4) {
    const int k = cmyk[3];
    const int c = k - ((255 - cmyk[0]) * k >> 8);
    const int m = k - ((255 - cmyk[1]) * k >> 8);
    const int y = k - ((255 - cmyk[2]) * k >> 8);
    if (grey) {
      *out++ = static_cast<unsigned char>((y * 1868 + m * 9617 + c * 4899 + (1 << 13)) >> 14);
    } else {
      *out++ = static_cast<unsigned char>(y);
      *out++ = static_cast<unsigned char>(m);
      *out++ = static_cast<unsigned char>(c);
    }
  }
}

}  // namespace

cv::Mat decodeJpeg(const std::vector<unsigned char>& bytes, double max_pixels) {
  jpeg_decompress_struct info{};
  JpegError error;
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = onError;
  error.manager.output_message = onMessage;
  cv::Mat image;
  std::vector<unsigned char> cmyk;
  if (setjmp(error.jump)) {
    jpeg_destroy_decompress(&info);
    throw CodecError(std::string("JPEG: ") + error.message);
  }
  jpeg_create_decompress(&info);
  jpeg_mem_src(&info, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  if (static_cast<double>(info.image_width) * info.image_height > max_pixels) {
    const double width = info.image_width, height = info.image_height;
    jpeg_destroy_decompress(&info);
    checkPixels(width, height, max_pixels);
  }
  const bool colour = info.num_components > 1;
  const bool is_cmyk = info.num_components == 4;
  if (is_cmyk) {
    info.out_color_space = JCS_CMYK;
    info.out_color_components = 4;
  } else {
    info.out_color_space = colour ? JCS_EXT_BGR : JCS_GRAYSCALE;
    info.out_color_components = colour ? 3 : 1;
  }
  jpeg_start_decompress(&info);
  image.create(static_cast<int>(info.output_height), static_cast<int>(info.output_width),
               colour ? CV_8UC3 : CV_8UC1);
  if (is_cmyk) cmyk.resize(static_cast<size_t>(info.output_width) * 4);
  while (info.output_scanline < info.output_height) {
    const int y = static_cast<int>(info.output_scanline);
    JSAMPROW row = is_cmyk ? cmyk.data() : image.ptr(y);
    jpeg_read_scanlines(&info, &row, 1);
    if (is_cmyk) cmykRow(cmyk.data(), image.ptr(y), image.cols, !colour);
  }
  jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  return image;
}

std::vector<unsigned char> encodeJpegBytes(const cv::Mat& image, int quality) {
  if (image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    throw CodecError("JPEG: only 8-bit images of 1, 3 or 4 channels are written");
  }
  if (quality < 1 || quality > 100) throw CodecError("JPEG: quality outside 1-100");
  cv::Mat source = image;
  cv::Mat bgr;
  if (image.channels() == 4) {
    const int from_to[] = {0, 0, 1, 1, 2, 2};
    bgr.create(image.size(), CV_8UC3);
    cv::mixChannels(&image, 1, &bgr, 1, from_to, 3);
    source = bgr;
  }
  jpeg_compress_struct info{};
  JpegError error;
  info.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = onError;
  error.manager.output_message = onMessage;
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  if (setjmp(error.jump)) {
    jpeg_destroy_compress(&info);
    std::free(buffer);
    throw CodecError(std::string("JPEG: ") + error.message);
  }
  jpeg_create_compress(&info);
  jpeg_mem_dest(&info, &buffer, &size);
  info.image_width = static_cast<JDIMENSION>(source.cols);
  info.image_height = static_cast<JDIMENSION>(source.rows);
  const bool colour = source.channels() > 1;
  info.input_components = colour ? 3 : 1;
  info.in_color_space = colour ? JCS_EXT_BGR : JCS_GRAYSCALE;
  jpeg_set_defaults(&info);
  jpeg_set_quality(&info, quality, TRUE);
  jpeg_start_compress(&info, TRUE);
  while (info.next_scanline < info.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(source.ptr(static_cast<int>(info.next_scanline)));
    jpeg_write_scanlines(&info, &row, 1);
  }
  jpeg_finish_compress(&info);
  std::vector<unsigned char> out(buffer, buffer + size);
  jpeg_destroy_compress(&info);
  std::free(buffer);
  return out;
}

}  // namespace shufa::codec::detail
