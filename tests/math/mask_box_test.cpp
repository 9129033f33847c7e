// maskBox against a pixel-by-pixel reference, on masks and sub-images of every shape.
#include "math/mask_box.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <random>
#include <stdexcept>

namespace shufa::math {
namespace {

cv::Rect referenceBox(const cv::Mat& mask) {
  int top = mask.rows, bottom = -1, left = mask.cols, right = -1;
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<unsigned char>(y, x)) continue;
      top = std::min(top, y);
      bottom = std::max(bottom, y);
      left = std::min(left, x);
      right = std::max(right, x);
    }
  }
  return bottom < 0 ? cv::Rect() : cv::Rect(left, top, right - left + 1, bottom - top + 1);
}

TEST(MaskBox, EmptyMasksHaveAnEmptyBox) {
  EXPECT_EQ(maskBox(cv::Mat::zeros(37, 53, CV_8U)), cv::Rect());
  EXPECT_EQ(maskBox(cv::Mat()), cv::Rect());
}

TEST(MaskBox, OnePixelAnywhereIsItsOwnBox) {
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(7, 3), cv::Size(8, 2), cv::Size(17, 9)}) {
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        cv::Mat mask = cv::Mat::zeros(size, CV_8U);
        mask.at<unsigned char>(y, x) = 1;
        EXPECT_EQ(maskBox(mask), cv::Rect(x, y, 1, 1)) << size << " at " << x << "," << y;
      }
    }
  }
}

TEST(MaskBox, AgreesWithThePixelsOnRandomMasksAndSubImages) {
  std::mt19937 random(7);
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = 1 + static_cast<int>(random() % 90);
    const int cols = 1 + static_cast<int>(random() % 90);
    cv::Mat mask = cv::Mat::zeros(rows, cols, CV_8U);
    // From a single speck to strokes: a few lines of any width and nonzero value.
    const int shapes = static_cast<int>(random() % 4);
    for (int s = 0; s < shapes; ++s) {
      const cv::Point a(static_cast<int>(random() % cols), static_cast<int>(random() % rows));
      const cv::Point b(static_cast<int>(random() % cols), static_cast<int>(random() % rows));
      cv::line(mask, a, b, cv::Scalar(1 + static_cast<int>(random() % 255)),
               1 + static_cast<int>(random() % 5));
    }
    ASSERT_EQ(maskBox(mask), referenceBox(mask)) << "trial " << trial;
    const int x = static_cast<int>(random() % cols), y = static_cast<int>(random() % rows);
    const cv::Rect part(x, y, 1 + static_cast<int>(random() % (cols - x)),
                        1 + static_cast<int>(random() % (rows - y)));
    ASSERT_EQ(maskBox(mask(part)), referenceBox(mask(part))) << "trial " << trial << part;
  }
}

TEST(MaskBox, ReadsRowsThatOpenCvsBoundingRectCutsShort) {
  // opencv/opencv#24217 (fixed after 4.6, the version Debian 12 ships): a row of ink at the
  // left edge of an odd-width mask came back 1 pixel wide.
  for (const cv::Size size : {cv::Size(3, 4), cv::Size(5, 2), cv::Size(9, 6), cv::Size(19, 12)}) {
    cv::Mat mask = cv::Mat::zeros(size, CV_8U);
    mask.row(size.height - 1).colRange(0, 3).setTo(255);
    EXPECT_EQ(maskBox(mask), cv::Rect(0, size.height - 1, 3, 1)) << size;
  }
}

TEST(MaskBox, RefusesOtherTypes) {
  EXPECT_THROW(maskBox(cv::Mat::zeros(4, 4, CV_32F)), std::invalid_argument);
  EXPECT_THROW(maskBox(cv::Mat::zeros(4, 4, CV_8UC3)), std::invalid_argument);
}

}  // namespace
}  // namespace shufa::math
