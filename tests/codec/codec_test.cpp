// engine/codec against OpenCV's imgcodecs, the oracle it replaces: the same pixels from every
// kind of file both read, the same JPEG bytes, PNGs that read back as written.
#include <gtest/gtest.h>
#include <jpeglib.h>
#include <png.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <string>

#include "codec/codec.hpp"

namespace shufa::codec {
namespace {

cv::Mat testImage(int type, int seed = 1) {
  cv::Mat image(37, 53, type);
  cv::RNG random(seed);
  random.fill(image, cv::RNG::UNIFORM, 0, image.depth() == CV_16U ? 65536 : 256);
  // A gradient and a flat block too, so that not everything is noise.
  image(cv::Rect(0, 0, 20, 20)).setTo(cv::Scalar::all(image.depth() == CV_16U ? 40000 : 200));
  return image;
}

std::vector<unsigned char> cvEncode(const std::string& extension, const cv::Mat& image,
                                    const std::vector<int>& flags = {}) {
  std::vector<unsigned char> bytes;
  EXPECT_TRUE(cv::imencode(extension, image, bytes, flags)) << extension;
  return bytes;
}

void expectSamePixels(const cv::Mat& ours, const cv::Mat& theirs, const std::string& what) {
  ASSERT_FALSE(theirs.empty()) << what;
  ASSERT_EQ(ours.type(), theirs.type()) << what;
  ASSERT_EQ(ours.size(), theirs.size()) << what;
  EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0) << what;
}

void expectReadAsOpenCvReads(const std::vector<unsigned char>& bytes, const std::string& what) {
  expectSamePixels(decode(bytes), cv::imdecode(bytes, cv::IMREAD_UNCHANGED), what);
  const auto size = headerSize(bytes);
  ASSERT_TRUE(size.has_value()) << what;
  EXPECT_EQ(cv::Size(*size), cv::imdecode(bytes, cv::IMREAD_UNCHANGED).size()) << what;
}

/// A PNG written by libpng itself, in the forms OpenCV's encoder never writes.
std::vector<unsigned char> handMadePng(int color_type, int bit_depth, bool transparent,
                                       bool interlaced) {
  const int width = 23, height = 17;
  std::vector<unsigned char> out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_set_write_fn(
      png, &out,
      [](png_structp p, png_bytep data, png_size_t n) {
        auto* o = static_cast<std::vector<unsigned char>*>(png_get_io_ptr(p));
        o->insert(o->end(), data, data + n);
      },
      nullptr);
  png_set_IHDR(png, info, width, height, bit_depth, color_type,
               interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  std::vector<png_color> palette;
  if (color_type == PNG_COLOR_TYPE_PALETTE) {
    for (int i = 0; i < (1 << bit_depth); ++i)
      palette.push_back({static_cast<png_byte>(i * 37), static_cast<png_byte>(255 - i * 11),
                         static_cast<png_byte>(i * 5)});
    png_set_PLTE(png, info, palette.data(), static_cast<int>(palette.size()));
  }
  png_byte alpha[4] = {0, 128, 255, 64};
  png_color_16 key{};
  key.gray = 1;
  key.red = 3;
  if (transparent) {
    png_set_tRNS(png, info, color_type == PNG_COLOR_TYPE_PALETTE ? alpha : nullptr,
                 color_type == PNG_COLOR_TYPE_PALETTE ? 4 : 0, &key);
  }
  png_write_info(png, info);
  const int channels = png_get_channels(png, info);
  const size_t row_bytes = (static_cast<size_t>(width) * channels * bit_depth + 7) / 8;
  std::vector<std::vector<png_byte>> rows(height, std::vector<png_byte>(row_bytes));
  cv::RNG random(7);
  for (auto& row : rows)
    for (auto& byte : row) byte = static_cast<png_byte>(random.uniform(0, 256));
  std::vector<png_bytep> pointers;
  for (auto& row : rows) pointers.push_back(row.data());
  png_write_image(png, pointers.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

TEST(CodecPng, ReadsWhatOpenCvWritesAsOpenCvReadsIt) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4})
    expectReadAsOpenCvReads(cvEncode(".png", testImage(type)), "type " + std::to_string(type));
  expectReadAsOpenCvReads(cvEncode(".png", testImage(CV_8UC1), {cv::IMWRITE_PNG_BILEVEL, 1}),
                          "bilevel");
}

TEST(CodecPng, ReadsPaletteGreyAlphaTransparencyAndInterlaceAsOpenCvDoes) {
  struct Case {
    int color_type, bit_depth;
    bool transparent, interlaced;
  };
  for (const Case& c : std::vector<Case>{{PNG_COLOR_TYPE_PALETTE, 8, false, false},
                                         {PNG_COLOR_TYPE_PALETTE, 2, true, false},
                                         {PNG_COLOR_TYPE_PALETTE, 4, false, true},
                                         {PNG_COLOR_TYPE_GRAY, 1, false, false},
                                         {PNG_COLOR_TYPE_GRAY, 4, false, true},
                                         {PNG_COLOR_TYPE_GRAY, 8, true, false},
                                         {PNG_COLOR_TYPE_GRAY_ALPHA, 8, false, false},
                                         {PNG_COLOR_TYPE_GRAY_ALPHA, 16, false, true},
                                         {PNG_COLOR_TYPE_RGB, 8, true, false},
                                         {PNG_COLOR_TYPE_RGB, 16, false, true},
                                         {PNG_COLOR_TYPE_RGB_ALPHA, 8, false, true}}) {
    expectReadAsOpenCvReads(
        handMadePng(c.color_type, c.bit_depth, c.transparent, c.interlaced),
        "colour type " + std::to_string(c.color_type) + ", " + std::to_string(c.bit_depth) +
            " bits" + (c.transparent ? ", tRNS" : "") + (c.interlaced ? ", interlaced" : ""));
  }
}

TEST(CodecPng, WritesWhatReadsBackTheSame) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    const cv::Mat image = testImage(type, 3);
    for (bool sub : {true, false}) {
      PngOptions options;
      options.sub_filter = sub;
      options.compression_level = sub ? 1 : 6;
      const auto bytes = encodePng(image, options);
      expectSamePixels(cv::imdecode(bytes, cv::IMREAD_UNCHANGED), image,
                       "type " + std::to_string(type));
      expectSamePixels(decode(bytes), image, "type " + std::to_string(type));
    }
  }
  cv::Mat mask = cv::Mat::zeros(40, 41, CV_8UC1);
  cv::circle(mask, {20, 20}, 12, cv::Scalar(255), -1);
  PngOptions bilevel;
  bilevel.bilevel = true;
  bilevel.run_length = true;
  const auto bytes = encodePng(mask, bilevel);
  EXPECT_EQ(bytes[24], 1) << "bit depth";  // IHDR: width, height, then the bit depth
  expectSamePixels(cv::imdecode(bytes, cv::IMREAD_UNCHANGED), mask, "bilevel");
  EXPECT_THROW(encodePng(cv::Mat(3, 3, CV_32FC1)), CodecError);
  EXPECT_THROW(encodePng(testImage(CV_8UC3), bilevel), CodecError);
}

TEST(CodecJpeg, ReadsAsOpenCvReadsAndWritesTheSameBytes) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
    const cv::Mat image = testImage(type, 5);
    for (int quality : {35, 85, 95}) {
      const auto theirs = cvEncode(".jpg", image, {cv::IMWRITE_JPEG_QUALITY, quality});
      EXPECT_EQ(encodeJpeg(image, quality), theirs) << "type " << type << ", quality " << quality;
      expectReadAsOpenCvReads(theirs, "JPEG of type " + std::to_string(type));
    }
  }
  expectReadAsOpenCvReads(cvEncode(".jpg", testImage(CV_8UC3), {cv::IMWRITE_JPEG_PROGRESSIVE, 1}),
                          "progressive");
  EXPECT_THROW(encodeJpeg(testImage(CV_16UC1)), CodecError);
  EXPECT_THROW(encodeJpeg(testImage(CV_8UC3), 0), CodecError);
}

// A four-channel (CMYK) JPEG, as print workflows save them, written by libjpeg itself.
TEST(CodecJpeg, ReadsCmykAsOpenCvReadsIt) {
  const cv::Mat cmyk = testImage(CV_8UC4, 9);
  jpeg_compress_struct info{};
  jpeg_error_mgr error{};
  info.err = jpeg_std_error(&error);
  jpeg_create_compress(&info);
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&info, &buffer, &size);
  info.image_width = cmyk.cols;
  info.image_height = cmyk.rows;
  info.input_components = 4;
  info.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&info);
  jpeg_start_compress(&info, TRUE);
  while (info.next_scanline < info.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(cmyk.ptr(static_cast<int>(info.next_scanline)));
    jpeg_write_scanlines(&info, &row, 1);
  }
  jpeg_finish_compress(&info);
  const std::vector<unsigned char> bytes(buffer, buffer + size);
  jpeg_destroy_compress(&info);
  std::free(buffer);
  expectReadAsOpenCvReads(bytes, "CMYK JPEG");
}

void putLittleEndian(std::vector<unsigned char>& b, size_t at, uint32_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) b[at + i] = static_cast<unsigned char>(value >> (8 * i));
}

/// An uncompressed bitmap of `bpp` bits with a colour palette where it has one.
std::vector<unsigned char> handMadeBmp(int bpp, int width, int height) {
  const int palette = bpp <= 8 ? 1 << bpp : 0;
  const size_t stride = ((static_cast<size_t>(width) * bpp + 31) / 32) * 4;
  const size_t offset = 14 + 40 + 4 * palette;
  std::vector<unsigned char> b(offset + stride * std::abs(height), 0);
  b[0] = 'B';
  b[1] = 'M';
  putLittleEndian(b, 2, static_cast<uint32_t>(b.size()), 4);
  putLittleEndian(b, 10, static_cast<uint32_t>(offset), 4);
  putLittleEndian(b, 14, 40, 4);
  putLittleEndian(b, 18, static_cast<uint32_t>(width), 4);
  putLittleEndian(b, 22, static_cast<uint32_t>(height), 4);
  putLittleEndian(b, 26, 1, 2);
  putLittleEndian(b, 28, static_cast<uint32_t>(bpp), 2);
  for (int i = 0; i < palette; ++i) {
    b[54 + 4 * i] = static_cast<unsigned char>(i * 40);
    b[54 + 4 * i + 1] = static_cast<unsigned char>(255 - i * 17);
    b[54 + 4 * i + 2] = static_cast<unsigned char>(i * 3);
  }
  cv::RNG random(11);
  for (size_t i = offset; i < b.size(); ++i)
    b[i] = static_cast<unsigned char>(random.uniform(0, 256));
  return b;
}

TEST(CodecBmp, ReadsAsOpenCvReads) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4})
    expectReadAsOpenCvReads(cvEncode(".bmp", testImage(type)),
                            "BMP of type " + std::to_string(type));
  for (int bpp : {1, 4, 8, 16, 24, 32}) {
    expectReadAsOpenCvReads(handMadeBmp(bpp, 29, 13), std::to_string(bpp) + "-bit BMP");
    expectReadAsOpenCvReads(handMadeBmp(bpp, 29, -13), std::to_string(bpp) + "-bit top-down BMP");
  }
  auto rle = handMadeBmp(8, 29, 13);
  putLittleEndian(rle, 30, 1, 4);
  try {
    decode(rle);
    ADD_FAILURE() << "an RLE bitmap was read";
  } catch (const CodecError& error) {
    EXPECT_NE(std::string(error.what()).find("RLE"), std::string::npos) << error.what();
  }
}

TEST(CodecTiffAndWebp, ReadAsOpenCvReads) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
    expectReadAsOpenCvReads(cvEncode(".tiff", testImage(type)),
                            "TIFF of type " + std::to_string(type));
  }
  for (int type : {CV_8UC3, CV_8UC4}) {
    expectReadAsOpenCvReads(cvEncode(".webp", testImage(type), {cv::IMWRITE_WEBP_QUALITY, 101}),
                            "lossless WebP of type " + std::to_string(type));
    expectReadAsOpenCvReads(cvEncode(".webp", testImage(type), {cv::IMWRITE_WEBP_QUALITY, 60}),
                            "lossy WebP of type " + std::to_string(type));
  }
}

// Whatever arrives, an answer in one line and no crash: cut files, wrong bytes, nothing.
TEST(CodecErrors, CutOrForeignBytesAreOneLineErrors) {
  std::vector<std::vector<unsigned char>> files = {
      cvEncode(".png", testImage(CV_8UC3)), cvEncode(".jpg", testImage(CV_8UC3)),
      cvEncode(".bmp", testImage(CV_8UC3)), cvEncode(".tiff", testImage(CV_8UC3)),
      cvEncode(".webp", testImage(CV_8UC3))};
  for (const auto& file : files) {
    for (size_t keep : {size_t{0}, size_t{4}, size_t{16}, file.size() / 2}) {
      const std::vector<unsigned char> cut(file.begin(), file.begin() + keep);
      try {
        const cv::Mat image = decode(cut);
        // JPEG and TIFF decoders may fill a cut file's missing rows; what they give is whole.
        EXPECT_FALSE(image.empty());
      } catch (const CodecError& error) {
        EXPECT_EQ(std::string(error.what()).find('\n'), std::string::npos) << error.what();
      }
    }
  }
  EXPECT_THROW(decode({'G', 'I', 'F', '8', '9', 'a'}), CodecError);
  // A header asking for 100,000 x 100,000 pixels is refused before anything is allocated.
  auto huge = cvEncode(".png", testImage(CV_8UC1));
  for (size_t at : {size_t{16}, size_t{20}}) {
    huge[at] = 0;
    huge[at + 1] = 0x01;
    huge[at + 2] = 0x86;
    huge[at + 3] = 0xA0;
  }
  EXPECT_EQ(headerSize(huge), cv::Size2d(100000, 100000));
  EXPECT_THROW(decode(huge), ImageTooLarge);
  // Each decoder checks the size it reads itself, also where the header walk fails: this
  // JPEG's segment lengths are damaged, yet libjpeg finds its frame, 16,448 x 64,831 (found
  // by fuzz_codec: 1 GB allocated before the fix).
  auto jpeg = cvEncode(".jpg", testImage(CV_8UC1));
  size_t frame = 2;
  while (!(jpeg[frame] == 0xFF && jpeg[frame + 1] == 0xC0)) ++frame;
  jpeg[frame + 5] = 0xFD;  // height 0xFD3F
  jpeg[frame + 6] = 0x3F;
  jpeg[frame + 7] = 0x40;  // width 0x4040
  jpeg[frame + 8] = 0x40;
  // Stray bytes after the first segment: the walk loses its way, libjpeg skips them.
  const size_t after_first = 4 + ((jpeg[4] << 8) | jpeg[5]);
  jpeg.insert(jpeg.begin() + static_cast<std::ptrdiff_t>(after_first), {0x00, 0x11, 0x22});
  EXPECT_FALSE(headerSize(jpeg).has_value());
  try {
    decode(jpeg, 1e6);
    ADD_FAILURE() << "a 1-gigapixel JPEG was decoded";
  } catch (const ImageTooLarge& error) {
    EXPECT_NE(std::string(error.what()).find("16448 x 64831"), std::string::npos) << error.what();
  }
  EXPECT_THROW(decode(cvEncode(".webp", testImage(CV_8UC3)), 100), ImageTooLarge);
  EXPECT_THROW(decode(cvEncode(".tiff", testImage(CV_8UC3)), 100), ImageTooLarge);
  EXPECT_FALSE(headerSize({'G', 'I', 'F'}).has_value());
}

// The point of the module: no program links OpenCV's imgcodecs and what it brings.
TEST(CodecPrograms, LinkNeitherImgcodecsNorGdal) {
  for (const char* program : {SHUFA_BINARY, SHUFA_SERVER_BINARY, SHUFA_ARMSIM_BINARY}) {
    const std::string command = std::string("ldd ") + program + " 2>&1";
    std::string listing;
    if (FILE* pipe = ::popen(command.c_str(), "r")) {
      char buffer[4096];
      while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) listing.append(buffer, n);
      ::pclose(pipe);
    }
    ASSERT_NE(listing.find("libc.so"), std::string::npos) << program << "\n" << listing;
    EXPECT_EQ(listing.find("libopencv_imgcodecs"), std::string::npos) << program;
    EXPECT_EQ(listing.find("libgdal"), std::string::npos) << program;
  }
}

}  // namespace
}  // namespace shufa::codec
