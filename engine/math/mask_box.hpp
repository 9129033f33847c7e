// The box of a mask's ink, the call every per-stroke step begins with.
#pragma once

#include <opencv2/core.hpp>

namespace shufa::math {

/// The smallest rectangle holding every nonzero pixel of a CV_8UC1 mask (an ROI is fine),
/// as cv::boundingRect gives it (an empty Rect when there is none), but skipping blank
/// stretches eight pixels at a time: stroke masks are mostly paper. Throws
/// std::invalid_argument for another type.
cv::Rect maskBox(const cv::Mat& mask);

}  // namespace shufa::math
