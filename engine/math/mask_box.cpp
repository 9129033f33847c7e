#include "math/mask_box.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace shufa::math {
namespace {

/// Index of the first nonzero byte in [from, to), or to when there is none.
int firstInk(const unsigned char* row, int from, int to) {
  int x = from;
  for (; x + 8 <= to; x += 8) {
    std::uint64_t word;
    std::memcpy(&word, row + x, sizeof word);
    if (word != 0) break;
  }
  while (x < to && row[x] == 0) ++x;
  return x;
}

/// Index of the last nonzero byte in [from, to), or from - 1 when there is none.
int lastInk(const unsigned char* row, int from, int to) {
  int x = to;
  for (; x - 8 >= from; x -= 8) {
    std::uint64_t word;
    std::memcpy(&word, row + x - 8, sizeof word);
    if (word != 0) break;
  }
  while (x > from && row[x - 1] == 0) --x;
  return x - 1;
}

}  // namespace

cv::Rect maskBox(const cv::Mat& mask) {
  if (mask.type() != CV_8UC1) {
    throw std::invalid_argument("maskBox: the mask must be CV_8UC1, got type " +
                                std::to_string(mask.type()));
  }
  int top = -1, bottom = -1, left = mask.cols, right = -1;
  for (int y = 0; y < mask.rows; ++y) {
    const unsigned char* row = mask.ptr<unsigned char>(y);
    const int first = firstInk(row, 0, mask.cols);
    if (first == mask.cols) continue;
    if (top < 0) top = y;
    bottom = y;
    left = std::min(left, first);
    // Only ink right of what is known can widen the box.
    right = std::max(right, lastInk(row, std::max(first, right + 1), mask.cols));
  }
  if (top < 0) return {};
  return {left, top, right - left + 1, bottom - top + 1};
}

}  // namespace shufa::math
