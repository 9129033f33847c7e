// TIFF through libtiff's RGBA interface: 8 bits per channel, grey as one channel, an alpha
// sample as BGRA. (OpenCV keeps 16-bit TIFFs at 16 bits; the engine takes 8 either way.)
#include <tiffio.h>

#include <cstdarg>
#include <cstring>
#include <mutex>

#include "codec/formats.hpp"

namespace shufa::codec::detail {
namespace {

struct Memory {
  const std::vector<unsigned char>* bytes;
  toff_t at = 0;
};

tsize_t readMemory(thandle_t handle, tdata_t into, tsize_t size) {
  auto* m = static_cast<Memory*>(handle);
  const toff_t left = m->at < m->bytes->size() ? m->bytes->size() - m->at : 0;
  const auto count = static_cast<toff_t>(size) < left ? static_cast<toff_t>(size) : left;
  std::memcpy(into, m->bytes->data() + m->at, count);
  m->at += count;
  return static_cast<tsize_t>(count);
}

tsize_t writeNothing(thandle_t, tdata_t, tsize_t) { return 0; }

toff_t seekMemory(thandle_t handle, toff_t offset, int whence) {
  auto* m = static_cast<Memory*>(handle);
  const toff_t base = whence == SEEK_CUR ? m->at : whence == SEEK_END ? m->bytes->size() : 0;
  m->at = base + offset;
  return m->at;
}

int closeNothing(thandle_t) { return 0; }
toff_t sizeOf(thandle_t handle) { return static_cast<Memory*>(handle)->bytes->size(); }
int mapNothing(thandle_t, tdata_t*, toff_t*) { return 0; }
void unmapNothing(thandle_t, tdata_t, toff_t) {}

// libtiff reports through process-wide handlers; silenced (our one-line errors say enough).
void quiet(const char*, const char*, va_list) {}

struct Tiff {
  Memory memory;
  TIFF* tiff = nullptr;
  explicit Tiff(const std::vector<unsigned char>& bytes) : memory{&bytes} {
    static std::once_flag once;
    std::call_once(once, [] {
      TIFFSetErrorHandler(quiet);
      TIFFSetWarningHandler(quiet);
    });
    tiff = TIFFClientOpen("upload", "rm", &memory, readMemory, writeNothing, seekMemory,
                          closeNothing, sizeOf, mapNothing, unmapNothing);
    if (!tiff) throw CodecError("TIFF: not a readable TIFF");
  }
  ~Tiff() { TIFFClose(tiff); }
  Tiff(const Tiff&) = delete;
  Tiff& operator=(const Tiff&) = delete;
};

}  // namespace

std::optional<cv::Size> tiffSize(const std::vector<unsigned char>& bytes) {
  if (bytes.size() < 8 ||
      !((bytes[0] == 'I' && bytes[1] == 'I') || (bytes[0] == 'M' && bytes[1] == 'M')))
    return std::nullopt;
  try {
    Tiff t(bytes);
    uint32_t width = 0, height = 0;
    TIFFGetField(t.tiff, TIFFTAG_IMAGEWIDTH, &width);
    TIFFGetField(t.tiff, TIFFTAG_IMAGELENGTH, &height);
    return cv::Size(static_cast<int>(std::min<uint32_t>(width, 1u << 30)),
                    static_cast<int>(std::min<uint32_t>(height, 1u << 30)));
  } catch (const CodecError&) {
    return std::nullopt;
  }
}

cv::Mat decodeTiff(const std::vector<unsigned char>& bytes, double max_pixels) {
  Tiff t(bytes);
  uint32_t width = 0, height = 0;
  uint16_t samples = 1, photometric = PHOTOMETRIC_MINISBLACK, extra = 0;
  uint16_t* extra_types = nullptr;
  TIFFGetField(t.tiff, TIFFTAG_IMAGEWIDTH, &width);
  TIFFGetField(t.tiff, TIFFTAG_IMAGELENGTH, &height);
  TIFFGetFieldDefaulted(t.tiff, TIFFTAG_SAMPLESPERPIXEL, &samples);
  TIFFGetFieldDefaulted(t.tiff, TIFFTAG_PHOTOMETRIC, &photometric);
  TIFFGetFieldDefaulted(t.tiff, TIFFTAG_EXTRASAMPLES, &extra, &extra_types);
  if (width == 0 || height == 0 || width > (1u << 20) || height > (1u << 20))
    throw CodecError("TIFF: bad size");
  checkPixels(width, height, max_pixels);
  char message[1024] = "";
  if (!TIFFRGBAImageOK(t.tiff, message)) throw CodecError(std::string("TIFF: ") + message);
  std::vector<uint32_t> rgba(static_cast<size_t>(width) * height);
  if (!TIFFReadRGBAImageOriented(t.tiff, width, height, rgba.data(), ORIENTATION_TOPLEFT, 0))
    throw CodecError("TIFF: the pixels cannot be read");
  const bool grey =
      (photometric == PHOTOMETRIC_MINISBLACK || photometric == PHOTOMETRIC_MINISWHITE) &&
      samples - extra == 1;
  const bool alpha = extra > 0;
  const int channels = grey && !alpha ? 1 : alpha ? 4 : 3;
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(CV_8U, channels));
  for (int y = 0; y < image.rows; ++y) {
    const uint32_t* in = rgba.data() + static_cast<size_t>(y) * width;
    unsigned char* out = image.ptr(y);
    for (int x = 0; x < image.cols; ++x) {
      const uint32_t p = in[x];
      if (channels == 1) {
        out[x] = static_cast<unsigned char>(TIFFGetR(p));
        continue;
      }
      out[channels * x] = static_cast<unsigned char>(TIFFGetB(p));
      out[channels * x + 1] = static_cast<unsigned char>(TIFFGetG(p));
      out[channels * x + 2] = static_cast<unsigned char>(TIFFGetR(p));
      if (channels == 4) out[channels * x + 3] = static_cast<unsigned char>(TIFFGetA(p));
    }
  }
  return image;
}

}  // namespace shufa::codec::detail
