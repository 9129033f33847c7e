// The paper's decomposition, one function per step, over plain data. decompose() in
// decompose.hpp chains them; they are public so each step can be tested on its own.
#pragma once

#include <vector>

#include "decompose/bridge_trees.hpp"
#include "decompose/decompose.hpp"

namespace shufa::decompose {

/// Any 8/16-bit grey, BGR or BGRA image -> 8-bit grey or BGR; transparency counts as paper.
cv::Mat toEightBit(const cv::Mat& image);

/// Any 8/16-bit grey, BGR or BGRA image -> 8-bit grey; transparency counts as paper.
cv::Mat toGrey(const cv::Mat& image);

/// Ink/paper threshold by Otsu; ink is the darker class. Throws DecomposeError on a blank
/// (near-uniform) image.
double inkThreshold(const cv::Mat& grey);

/// Clears the 8-connected pieces of ink (nonzero) smaller than min_area_px.
void dropSpecks(cv::Mat& binary, int min_area_px);

/// Ink = 255 where grey <= threshold; connected specks below min_area_px are dropped.
cv::Mat binarize(const cv::Mat& grey, double threshold, int min_area_px);

/// The input cropped to its ink, scaled (aspect kept) into the working frame.
struct WorkingFrame {
  cv::Mat grey;
  cv::Mat binary;  ///< ink = 255
  FrameTransform transform;
};

/// II-C-1 normalisation; binary_input locates the ink. Throws DecomposeError if none.
WorkingFrame toWorkingFrame(const cv::Mat& grey, const cv::Mat& binary_input, double threshold,
                            const DecomposeParams& params);

/// Twice the signed area of a closed polygon in image coordinates (y down): positive when
/// it runs clockwise on screen.
double signedArea2(const std::vector<cv::Point>& points);

/// Eight-direction border following of every ink boundary (outer and hole), each ordered
/// clockwise on screen (ink on the right) and starting at its rightmost point; contours
/// are sorted by their rightmost point, right to left.
std::vector<Contour> extractContours(const cv::Mat& binary);

/// Harris response of the (slightly smoothed) binary image, CV_32F.
cv::Mat harrisResponse(const cv::Mat& binary, const DecomposeParams& params);

/// II-C-2 (I): contour points that are local maxima of the Harris response along the
/// contour and above harris_quality * the strongest response; clockwise order.
std::vector<CornerCandidate> findCornerCandidates(const std::vector<Contour>& contours,
                                                  const cv::Mat& response,
                                                  const DecomposeParams& params);

/// II-C-2 (II): sets tangent ends and is_cross_corner: both tangents, extended delta px
/// beyond the corner, end strictly inside the ink.
void applyTangentTest(std::vector<CornerCandidate>& candidates,
                      const std::vector<Contour>& contours, const cv::Mat& binary,
                      const DecomposeParams& params);

/// Step 2: the real cross-corners numbered clockwise from each contour's rightmost point.
std::vector<ContourIndex> numberCrossCorners(const std::vector<CornerCandidate>& candidates);

/// Steps 3-9: where the walk may cut across on arriving at each cross-corner.
struct LinkTable {
  /// partners[i]: indices into cross_corners, most preferred first; a cut already walked is
  /// passed over. The paper's method gives at most one.
  std::vector<std::vector<int>> partners;
  std::vector<CornerLink> links;  ///< The same cuts, as a list for display.

  /// The first choice of every corner, -1 where it has none.
  std::vector<int> arrivalLinks() const {
    std::vector<int> first;
    for (const auto& options : partners) first.push_back(options.empty() ? -1 : options.front());
    return first;
  }
};
LinkTable linkCrossCorners(const std::vector<ContourIndex>& cross_corners,
                           const std::vector<Contour>& contours, const DecomposeParams& params);

/// Steps 10-13: walks the contours clockwise from the rightmost unused point, jumping
/// across each link it arrives at, until every contour point belongs to a stroke contour.
/// Loops that enclose no area clockwise (holes) are dropped.
std::vector<std::vector<cv::Point>> traceStrokeContours(
    const std::vector<Contour>& contours, const std::vector<ContourIndex>& cross_corners,
    const LinkTable& table);

/// Bridge method, corners: contour points where the boundary turns back against the ink
/// (a left turn with ink on the right) by more than corner_min_turn_rad, one per turn.
std::vector<CornerCandidate> findConcaveCorners(const std::vector<Contour>& contours,
                                                const DecomposeParams& params);

/// A pair of concave corners the bridge formula would join, for the learned check.
struct BridgeCandidate {
  int first = 0;  ///< Index into the corners; first < second.
  int second = 0;
  cv::Point2d first_point, second_point;  ///< Working frame.
  BridgeFeatures features{};
};

/// Bridge method, candidates: every pair of corners whose formula score beats leaving both
/// unbridged (bridge_min_score), described for the learned check (bridge_trees.hpp).
std::vector<BridgeCandidate> bridgeCandidates(const std::vector<ContourIndex>& corners,
                                              const std::vector<Contour>& contours,
                                              const cv::Mat& binary, const DecomposeParams& params);

/// Bridge method, pairing: a global assignment of concave corners to partners (or to
/// none) that continues each corner's incoming edge across the bridge into the partner's
/// outgoing edge; bridges must run through ink, and the learned check must give a candidate
/// at least bridge_min_probability. Partners are ordered straightest first.
LinkTable matchBridges(const std::vector<ContourIndex>& corners,
                       const std::vector<Contour>& contours, const cv::Mat& binary,
                       const DecomposeParams& params);

/// Bridge method, joins: a corner left without a partner where two strokes meet in an L
/// (the corners of 口, the top of 厂) is cut straight across the shorter arm, to a new
/// corner appended to corners. Folds (横折: arms left and down) stay whole.
void cutJoins(std::vector<ContourIndex>& corners, LinkTable& table,
              const std::vector<Contour>& contours, const cv::Mat& binary,
              const DecomposeParams& params);

/// II-C-4 fill: the closed stroke contour filled, grown by grow_px (a contour drawn from
/// a coarser frame lies half a coarse pixel inside the ink), clipped to the ink. CV_8U 0/255.
cv::Mat fillStroke(const std::vector<cv::Point>& stroke_contour, const cv::Mat& binary,
                   int grow_px = 0);

/// II-C-4 skeleton by scan lines (Hou et al.): rho = height / width of the stroke's box;
/// rho <= threshold scans columns left to right, else rows top to bottom; each scan line
/// contributes the midpoint of the ink run nearest the previous point.
std::vector<cv::Point2d> scanSkeleton(const cv::Mat& mask, double rho_threshold);

/// Width of the stroke at each point: twice the distance from the point to the nearest
/// pixel outside the mask (the pen-pressure trace the paper could not extract).
std::vector<double> widthProfile(const cv::Mat& mask, const std::vector<cv::Point2d>& points);

/// Whether a scan-line skeleton runs against the writing direction. Scans already run left
/// to right or top to bottom; only strokes rising to the right are ambiguous (a 提 starts
/// at its lower left, a 撇 at its upper right): they start at the thicker end when one end
/// is direction_thickness_ratio times thicker than the other, else where the scan began.
bool runsBackwards(const std::vector<cv::Point2d>& skeleton, const std::vector<double>& widths,
                   const DecomposeParams& params);

/// Eq. 2/5: the first point, then the difference of each point to the one before.
std::vector<cv::Point2d> toDeltaRepresentation(const std::vector<cv::Point2d>& points);

/// Splits a stroke mask (0/255, working frame) whose skeleton branches into one mask per
/// path that runs straight through each junction; {mask} when it does not branch.
std::vector<cv::Mat> splitBranches(const cv::Mat& mask, const DecomposeParams& params);

/// A walked stroke piece: its outline and its mask (0/255), working frame.
struct StrokePiece {
  std::vector<cv::Point> outline;
  cv::Mat mask;
};

/// Joins pieces that are one stroke a crossing cut in two (the 竖 of 木 above and below its
/// 横, the head of 女's 撇 above the 横): two pieces at most rejoin_max_gap_widths apart
/// that run on into each other in a straight line, first judged where each touches the
/// stroke between them, then at their skeleton ends, across at least rejoin_min_crossed of
/// that stroke's own ink. The joined mask takes the crossing too (the stroke between keeps
/// it), and is split again where its skeleton now branches (禾: the lower 竖 and the 撇
/// leave the crossing as one piece). stroke_width_px <= 0 leaves the pieces as they are.
void rejoinCrossedStrokes(std::vector<StrokePiece>& pieces, const cv::Mat& binary,
                          double stroke_width_px, const DecomposeParams& params);

}  // namespace shufa::decompose
