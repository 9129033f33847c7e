// Uncompressed Windows and OS/2 bitmaps, read as OpenCV 4.6's BMP decoder reads them: a grey
// palette as one channel, 32 bits as BGR (BGRA with bit fields), 16 bits widened by shifts.
#include <cstdint>
#include <cstdlib>

#include "codec/formats.hpp"

namespace shufa::codec::detail {
namespace {

constexpr uint32_t kRgb = 0, kBitFields = 3;

uint32_t le(const std::vector<unsigned char>& b, size_t at, int bytes) {
  if (at + bytes > b.size()) throw CodecError("BMP: cut short");
  uint32_t value = 0;
  for (int i = bytes - 1; i >= 0; --i) value = (value << 8) | b[at + i];
  return value;
}

struct Header {
  int width = 0, height = 0, bpp = 0;
  bool bottom_up = true;
  uint32_t compression = kRgb;
  size_t pixels = 0, palette = 0, header_size = 0;
  int palette_entries = 0, palette_stride = 4;
  uint32_t masks[4] = {0, 0, 0, 0};  // red, green, blue, alpha
};

Header readHeader(const std::vector<unsigned char>& b) {
  if (b.size() < 26 || b[0] != 'B' || b[1] != 'M') throw CodecError("BMP: no BM signature");
  Header h;
  h.pixels = le(b, 10, 4);
  h.header_size = le(b, 14, 4);
  if (h.header_size == 12) {
    h.width = static_cast<int>(le(b, 18, 2));
    h.height = static_cast<int>(le(b, 20, 2));
    h.bpp = static_cast<int>(le(b, 24, 2));
    h.palette_stride = 3;
  } else if (h.header_size >= 40 && h.header_size <= 124) {
    h.width = static_cast<int32_t>(le(b, 18, 4));
    const auto height = static_cast<int32_t>(le(b, 22, 4));
    h.bottom_up = height > 0;
    h.height = height == INT32_MIN ? 0 : std::abs(height);
    h.bpp = static_cast<int>(le(b, 28, 2));
    h.compression = le(b, 30, 4);
    h.palette_entries = static_cast<int>(le(b, 46, 4));
    if (h.compression == kBitFields) {
      for (int i = 0; i < (h.header_size >= 56 ? 4 : 3); ++i) h.masks[i] = le(b, 54 + 4 * i, 4);
    }
  } else {
    throw CodecError("BMP: unknown header of " + std::to_string(h.header_size) + " bytes");
  }
  if (h.width <= 0 || h.height <= 0 || h.width > 1 << 20 || h.height > 1 << 20)
    throw CodecError("BMP: bad size");
  const bool known =
      h.bpp == 1 || h.bpp == 4 || h.bpp == 8 || h.bpp == 16 || h.bpp == 24 || h.bpp == 32;
  if (!known) throw CodecError("BMP: " + std::to_string(h.bpp) + " bits per pixel");
  if (h.compression != kRgb && !(h.compression == kBitFields && (h.bpp == 16 || h.bpp == 32)))
    throw CodecError("BMP: compressed (RLE) bitmaps are not read; save it as PNG");
  h.palette = 14 + h.header_size + (h.compression == kBitFields && h.header_size == 40 ? 12 : 0);
  if (h.bpp <= 8) {
    if (h.palette_entries <= 0 || h.palette_entries > (1 << h.bpp)) h.palette_entries = 1 << h.bpp;
  }
  return h;
}

}  // namespace

cv::Mat decodeBmp(const std::vector<unsigned char>& b, double max_pixels) {
  const Header h = readHeader(b);
  checkPixels(h.width, h.height, max_pixels);
  const size_t stride = ((static_cast<size_t>(h.width) * h.bpp + 31) / 32) * 4;
  if (h.pixels > b.size() || stride * h.height > b.size() - h.pixels)
    throw CodecError("BMP: cut short");
  std::vector<cv::Vec3b> palette;
  bool grey = true;
  if (h.bpp <= 8) {
    for (int i = 0; i < h.palette_entries; ++i) {
      const size_t at = h.palette + static_cast<size_t>(i) * h.palette_stride;
      if (at + 3 > b.size()) throw CodecError("BMP: cut short");
      palette.emplace_back(b[at], b[at + 1], b[at + 2]);
      grey &= b[at] == b[at + 1] && b[at + 1] == b[at + 2];
    }
    palette.resize(static_cast<size_t>(1) << h.bpp, cv::Vec3b(0, 0, 0));
  } else {
    grey = false;
  }
  bool alpha = false;
  bool is565 = false;
  if (h.compression == kBitFields) {
    if (h.bpp == 32) {
      if (h.masks[0] != 0xff0000 || h.masks[1] != 0xff00 || h.masks[2] != 0xff)
        throw CodecError("BMP: 32-bit fields other than BGRA");
      alpha = true;
    } else if (h.masks[0] == 0xf800 && h.masks[1] == 0x07e0 && h.masks[2] == 0x001f) {
      is565 = true;
    } else if (!(h.masks[0] == 0x7c00 && h.masks[1] == 0x03e0 && h.masks[2] == 0x001f)) {
      throw CodecError("BMP: 16-bit fields other than 555 or 565");
    }
  }
  cv::Mat image(h.height, h.width, grey ? CV_8UC1 : alpha ? CV_8UC4 : CV_8UC3);
  for (int r = 0; r < h.height; ++r) {
    const unsigned char* row = b.data() + h.pixels + stride * r;
    unsigned char* out = image.ptr(h.bottom_up ? h.height - 1 - r : r);
    for (int x = 0; x < h.width; ++x) {
      if (h.bpp <= 8) {
        const int bit = x * h.bpp;
        const int index = (row[bit / 8] >> (8 - h.bpp - bit % 8)) & ((1 << h.bpp) - 1);
        const cv::Vec3b& c = palette[index];
        if (grey) {
          out[x] = c[0];
        } else {
          for (int k = 0; k < 3; ++k) out[3 * x + k] = c[k];
        }
      } else if (h.bpp == 16) {
        const int t = row[2 * x] | (row[2 * x + 1] << 8);
        out[3 * x] = static_cast<unsigned char>(t << 3);
        out[3 * x + 1] = static_cast<unsigned char>(is565 ? (t >> 3) & ~3 : (t >> 2) & ~7);
        out[3 * x + 2] = static_cast<unsigned char>(is565 ? (t >> 8) & ~7 : (t >> 7) & ~7);
      } else {
        const int step = h.bpp / 8, channels = alpha ? 4 : 3;
        for (int k = 0; k < channels; ++k) out[channels * x + k] = row[step * x + k];
      }
    }
  }
  return image;
}

}  // namespace shufa::codec::detail
