// PNG through libpng: reading with the transforms cv::imdecode(IMREAD_UNCHANGED) applies,
// writing with a chosen zlib level and strategy.
#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <cstring>

#include "codec/formats.hpp"

namespace shufa::codec::detail {
namespace {

struct PngState {
  const unsigned char* data = nullptr;
  size_t size = 0;
  size_t at = 0;
  std::vector<unsigned char>* out = nullptr;
  char error[200] = "";
};

void onError(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngState*>(png_get_error_ptr(png));
  std::snprintf(state->error, sizeof state->error, "%s", message);
  png_longjmp(png, 1);
}

void onWarning(png_structp, png_const_charp) {}

void readBytes(png_structp png, png_bytep into, png_size_t count) {
  auto* state = static_cast<PngState*>(png_get_io_ptr(png));
  if (count > state->size - state->at) png_error(png, "cut short");
  std::memcpy(into, state->data + state->at, count);
  state->at += count;
}

void writeBytes(png_structp png, png_bytep from, png_size_t count) {
  auto* state = static_cast<PngState*>(png_get_io_ptr(png));
  state->out->insert(state->out->end(), from, from + count);
}

void flushNothing(png_structp) {}

}  // namespace

cv::Mat decodePng(const std::vector<unsigned char>& bytes, double max_pixels) {
  PngState state;
  state.data = bytes.data();
  state.size = bytes.size();
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, onError, onWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw CodecError("PNG: out of memory");
  }
  cv::Mat image;
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw CodecError(std::string("PNG: ") + state.error);
  }
  png_set_read_fn(png, &state, readBytes);
  png_read_info(png, info);
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  png_get_IHDR(png, info, &width, &height, &bit_depth, &color_type, nullptr, nullptr, nullptr);
  if (static_cast<double>(width) * height > max_pixels) {
    png_destroy_read_struct(&png, &info, nullptr);
    checkPixels(width, height, max_pixels);
  }
  // The type cv::imdecode gives: colour with transparency, or grey with alpha, as BGRA; a
  // transparent grey stays grey.
  int channels = 1;
  if (color_type == PNG_COLOR_TYPE_RGB || color_type == PNG_COLOR_TYPE_PALETTE) {
    png_bytep trans = nullptr;
    int num_trans = 0;
    png_color_16p trans_values = nullptr;
    png_get_tRNS(png, info, &trans, &num_trans, &trans_values);
    channels = num_trans > 0 ? 4 : 3;
  } else if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA || color_type == PNG_COLOR_TYPE_RGB_ALPHA) {
    channels = 4;
  }
  const int depth = bit_depth == 16 ? CV_16U : CV_8U;
  if (bit_depth == 16) {
    png_set_swap(png);
  }
  if (channels < 4) {
    png_set_strip_alpha(png);
  } else {
    png_set_tRNS_to_alpha(png);
  }
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) == 0 && bit_depth < 8)
    png_set_expand_gray_1_2_4_to_8(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) && channels > 1) {
    png_set_bgr(png);
  } else if (channels > 1) {
    png_set_gray_to_rgb(png);
  } else {
    png_set_rgb_to_gray(png, 1, 0.299, 0.587);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  image.create(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(depth, channels));
  rows.resize(height);
  for (png_uint_32 y = 0; y < height; ++y) rows[y] = image.ptr(static_cast<int>(y));
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return image;
}

std::vector<unsigned char> encodePngBytes(const cv::Mat& image, const PngOptions& options) {
  const int channels = image.channels();
  if (image.empty() || (image.depth() != CV_8U && image.depth() != CV_16U) ||
      (channels != 1 && channels != 3 && channels != 4)) {
    throw CodecError("PNG: only 8- or 16-bit images of 1, 3 or 4 channels are written");
  }
  if (options.bilevel && (image.depth() != CV_8U || channels != 1))
    throw CodecError("PNG: a one-bit image must come as 8-bit grey");
  if (options.compression_level < 0 || options.compression_level > 9)
    throw CodecError("PNG: compression level outside 0-9");
  std::vector<unsigned char> out;
  PngState state;
  state.out = &out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, onError, onWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    throw CodecError("PNG: out of memory");
  }
  std::vector<png_bytep> rows;
  cv::Mat packed;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw CodecError(std::string("PNG: ") + state.error);
  }
  png_set_write_fn(png, &state, writeBytes, flushNothing);
  const int color_type = channels == 1   ? PNG_COLOR_TYPE_GRAY
                         : channels == 3 ? PNG_COLOR_TYPE_RGB
                                         : PNG_COLOR_TYPE_RGBA;
  const int bit_depth = options.bilevel ? 1 : image.depth() == CV_16U ? 16 : 8;
  png_set_compression_level(png, options.compression_level);
  png_set_compression_strategy(png, options.run_length ? Z_RLE : Z_DEFAULT_STRATEGY);
  if (options.sub_filter) png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.cols),
               static_cast<png_uint_32>(image.rows), bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (channels > 1) png_set_bgr(png);
  if (bit_depth == 16) png_set_swap(png);
  const cv::Mat* source = &image;
  if (options.bilevel) {
    // libpng packs one byte per pixel holding 0 or 1.
    cv::compare(image, 0, packed, cv::CMP_NE);
    packed &= 1;
    png_set_packing(png);
    source = &packed;
  }
  rows.resize(static_cast<size_t>(image.rows));
  for (int y = 0; y < image.rows; ++y) rows[y] = const_cast<png_bytep>(source->ptr(y));
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace shufa::codec::detail
