// (e) engine/codec alone: every image decoder on any bytes, fast enough for millions of runs.
// Whatever decodes is encoded again as PNG and read back.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "codec/codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<unsigned char> bytes(data, data + size);
  // Small images only, so that a run stays short; the cap is the callers' business.
  if (const auto header = shufa::codec::headerSize(bytes); header && header->area() > 1 << 20)
    return 0;
  try {
    const cv::Mat image = shufa::codec::decode(bytes);
    if (image.empty()) return 0;
    const cv::Mat again = shufa::codec::decode(shufa::codec::encodePng(image));
    if (again.size() != image.size() || again.type() != image.type()) __builtin_trap();
  } catch (const shufa::codec::CodecError&) {
  }
  return 0;
}
