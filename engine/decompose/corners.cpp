// Cross-corner detection (II-C-2): Harris candidates on the contour, then the tangent test.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"

namespace shufa::decompose {
namespace {

cv::Point2d unit(cv::Point2d v) {
  const double length = std::hypot(v.x, v.y);
  return length > 0 ? v * (1.0 / length) : cv::Point2d(0, 0);
}

float peakNear(const cv::Mat& response, cv::Point p) {
  float best = -std::numeric_limits<float>::infinity();
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const cv::Point q(p.x + dx, p.y + dy);
      if (q.x >= 0 && q.y >= 0 && q.x < response.cols && q.y < response.rows) {
        best = std::max(best, response.at<float>(q));
      }
    }
  }
  return best;
}

bool strictlyInside(const cv::Mat& interior, cv::Point2d p) {
  const cv::Point q(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  if (q.x < 0 || q.y < 0 || q.x >= interior.cols || q.y >= interior.rows) return false;
  return interior.at<unsigned char>(q) != 0;
}

}  // namespace

cv::Mat harrisResponse(const cv::Mat& binary, const DecomposeParams& params) {
  cv::Mat smooth;
  binary.convertTo(smooth, CV_32F, 1.0 / 255);
  // The pixel staircase of a slanted edge is not a corner: smooth it away first.
  cv::GaussianBlur(smooth, smooth, cv::Size(5, 5), 1.0);
  cv::Mat response;
  cv::cornerHarris(smooth, response, params.paper.harris_block_size, params.paper.harris_aperture,
                   params.paper.harris_k);
  return response;
}

std::vector<CornerCandidate> findCornerCandidates(const std::vector<Contour>& contours,
                                                  const cv::Mat& response,
                                                  const DecomposeParams& params) {
  double strongest = 0;
  cv::minMaxLoc(response, nullptr, &strongest);
  const double floor = params.paper.harris_quality * strongest;
  std::vector<CornerCandidate> candidates;
  if (strongest <= 0) return candidates;
  const int window = std::max(1, params.paper.harris_min_separation);
  for (int c = 0; c < static_cast<int>(contours.size()); ++c) {
    const auto& points = contours[c].points;
    const int n = static_cast<int>(points.size());
    if (n < 2 * window + 1) continue;
    std::vector<float> along(n);
    for (int i = 0; i < n; ++i) along[i] = peakNear(response, points[i]);
    for (int i = 0; i < n; ++i) {
      if (along[i] <= floor) continue;
      // Local maximum along the contour; on a plateau the first point wins.
      bool is_peak = true;
      for (int d = 1; d <= window && is_peak; ++d) {
        is_peak = along[i] >= along[(i + d) % n] && along[i] > along[(i - d + n) % n];
      }
      if (!is_peak) continue;
      CornerCandidate candidate;
      candidate.at = {c, i};
      candidate.position = points[i];
      candidate.response = along[i];
      candidates.push_back(candidate);
    }
  }
  return candidates;
}

void applyTangentTest(std::vector<CornerCandidate>& candidates,
                      const std::vector<Contour>& contours, const cv::Mat& binary,
                      const DecomposeParams& params) {
  // "Inside the contour" means inside the ink, not on its boundary pixels: otherwise a
  // straight edge's own tangent would pass.
  cv::Mat interior;
  cv::erode(binary, interior, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)));
  for (auto& candidate : candidates) {
    const int iota = params.paper.tangent_iota_px;
    const cv::Point2d p = candidate.position;
    const cv::Point2d previous(contourPoint(contours, candidate.at, -iota));
    const cv::Point2d following(contourPoint(contours, candidate.at, iota));
    // Each tangent is continued past the corner: into the crossing stroke at a real
    // cross-corner, out into the paper at a stroke's end.
    candidate.tangent_end_previous = p + params.paper.tangent_delta_px * unit(p - previous);
    candidate.tangent_end_following = p + params.paper.tangent_delta_px * unit(p - following);
    candidate.is_cross_corner = strictlyInside(interior, candidate.tangent_end_previous) &&
                                strictlyInside(interior, candidate.tangent_end_following);
  }
}

std::vector<ContourIndex> numberCrossCorners(const std::vector<CornerCandidate>& candidates) {
  std::vector<ContourIndex> numbered;
  for (const auto& candidate : candidates) {
    if (candidate.is_cross_corner) numbered.push_back(candidate.at);
  }
  // Contours start at their rightmost point, so (contour, index) order is step 2's order.
  std::sort(numbered.begin(), numbered.end(), [](const ContourIndex& a, const ContourIndex& b) {
    return a.contour != b.contour ? a.contour < b.contour : a.index < b.index;
  });
  return numbered;
}

}  // namespace shufa::decompose
