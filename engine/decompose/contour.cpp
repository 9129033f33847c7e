// Contour extraction (II-C-1). OpenCV's border following (Suzuki-Abe) walks the
// eight-connected boundary pixels; we fix the orientation and the starting point.
#include <opencv2/imgproc.hpp>

#include <algorithm>

#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

size_t rightmostIndex(const std::vector<cv::Point>& points) {
  size_t best = 0;
  for (size_t i = 1; i < points.size(); ++i) {
    const cv::Point& p = points[i];
    const cv::Point& q = points[best];
    if (p.x > q.x || (p.x == q.x && p.y < q.y)) best = i;
  }
  return best;
}

}  // namespace

double signedArea2(const std::vector<cv::Point>& points) {
  double sum = 0;
  for (size_t i = 0, n = points.size(); i < n; ++i) {
    const cv::Point& a = points[i];
    const cv::Point& b = points[(i + 1) % n];
    sum += static_cast<double>(a.x) * b.y - static_cast<double>(b.x) * a.y;
  }
  return sum;
}

std::vector<Contour> extractContours(const cv::Mat& binary) {
  CV_Assert(binary.type() == CV_8UC1);
  std::vector<std::vector<cv::Point>> found;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(binary.clone(), found, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);

  std::vector<Contour> contours;
  for (size_t i = 0; i < found.size(); ++i) {
    Contour contour;
    contour.points = std::move(found[i]);
    contour.is_hole = hierarchy[i][3] >= 0;
    // Ink on the right: outer boundaries clockwise, hole boundaries counter-clockwise.
    const bool clockwise = signedArea2(contour.points) > 0;
    if (clockwise == contour.is_hole) std::reverse(contour.points.begin(), contour.points.end());
    std::rotate(contour.points.begin(), contour.points.begin() + rightmostIndex(contour.points),
                contour.points.end());
    contours.push_back(std::move(contour));
  }
  std::stable_sort(contours.begin(), contours.end(), [](const Contour& a, const Contour& b) {
    const cv::Point& p = a.points.front();
    const cv::Point& q = b.points.front();
    return p.x > q.x || (p.x == q.x && p.y < q.y);
  });
  return contours;
}

}  // namespace shufa::decompose
