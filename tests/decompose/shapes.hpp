// Synthetic inputs shared by the decomposition tests: ink 0 on paper 255.
#pragma once

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <vector>

#include "decompose/decompose.hpp"
#include "eval/eval.hpp"

namespace shufa::decompose::test_shapes {

inline DecomposeParams paramsFor(Method method) {
  DecomposeParams params;
  params.method = method;
  return params;
}

/// The tests that pin down the paper's method step by step run it explicitly.
inline DecomposeParams paperMethod() { return paramsFor(Method::kPaper); }

inline cv::Mat paper(int size = 160) { return cv::Mat(size, size, CV_8UC1, cv::Scalar(255)); }

inline cv::Mat withRects(const std::vector<cv::Rect>& rects, int size = 160) {
  cv::Mat image = paper(size);
  for (const auto& r : rects) cv::rectangle(image, r, cv::Scalar(0), cv::FILLED);
  return image;
}

/// A 0/255 mask of one rectangle.
inline cv::Mat rectMask(cv::Rect r, int size = 160) {
  cv::Mat mask = cv::Mat::zeros(size, size, CV_8UC1);
  cv::rectangle(mask, r, cv::Scalar(255), cv::FILLED);
  return mask;
}

/// Best IoU of the expected mask against any stroke.
inline double bestIoU(const DecompositionResult& result, const cv::Mat& expected) {
  double best = 0;
  for (const auto& s : result.strokes) best = std::max(best, eval::maskIoU(s.mask_input, expected));
  return best;
}

}  // namespace shufa::decompose::test_shapes
