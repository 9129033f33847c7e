// The box of a mask's ink, the call every per-stroke step begins with, and boxes grown
// within an image.
#pragma once

#include <opencv2/core.hpp>

namespace shufa::math {

/// The smallest rectangle holding every nonzero pixel of a CV_8UC1 mask (an ROI is fine),
/// as cv::boundingRect gives it (an empty Rect when there is none), but skipping blank
/// stretches eight pixels at a time: stroke masks are mostly paper. Throws
/// std::invalid_argument for another type.
cv::Rect maskBox(const cv::Mat& mask);

/// box grown by pad_px on every side, clipped to an image of the given size.
inline cv::Rect grownWithin(const cv::Rect& box, int pad_px, cv::Size image) {
  return (box - cv::Point(pad_px, pad_px) + cv::Size(2 * pad_px, 2 * pad_px)) &
         cv::Rect(cv::Point(0, 0), image);
}

}  // namespace shufa::math
