// Character decomposition (the paper's Section II-C): image -> binary -> contour ->
// Harris candidates -> real cross-corners -> stroke contours -> masks -> skeletons ->
// 15 points. Every intermediate is kept in DecompositionResult so a UI can show it.
#pragma once

#include <opencv2/core.hpp>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace shufa::decompose {

/// Which decomposition runs: the paper's Section II-C as printed, or shufa's bridge method.
enum class Method { kPaper, kBridges };

/// "paper" / "bridges"; parseMethod throws DecomposeError on anything else.
const char* methodName(Method method);
Method parseMethod(const std::string& name);

/// Cleaning a page before either method, and the limits on its size (preparePage, decomposePage).
struct PageParams {
  int working_size_px = 160;         ///< II-C-1: the working frame is 160 x 160.
  int margin_px = 8;                 ///< Blank border kept around the ink in the working frame.
  double max_input_megapixels = 50;  ///< Larger inputs are refused.
  double max_page_mask_megapixels = 2000;  ///< decomposePage: characters x strokes x image.
  /// Pages larger than this are cleaned at a smaller scale, and the result mapped back to
  /// the input (cleaning costs pixels x stroke width): down to this size, as long as their
  /// strokes stay prepare_min_stroke_width_px wide, and always until strokes are at most
  /// prepare_stroke_width_px wide.
  double prepare_max_megapixels = 4;
  double prepare_stroke_width_px = 48;
  double prepare_min_stroke_width_px = 12;
  int page_strokes_per_character = 12;    ///< Stroke count assumed for that estimate.
  int min_component_area_px = 6;          ///< Ink specks smaller than this are noise.
  bool clean_photo = true;                ///< Even lighting, drop grids and specks first.
  double background_kernel_ratio = 0.25;  ///< First paper estimate: closing this share of a side,
  double background_kernel_strokes = 3;   ///< then this many stroke widths.
  double edge_smoothing_strokes = 0.06;   ///< Gaussian sigma against ragged edges ...
  double noisy_paper_level = 3;           ///< ... when the paper's grey level varies this much.
  double deblur_min_sigma_px = 0.5;       ///< Edges blurred by at least this Gaussian sigma are ...
  double deblur_sigma_ratio = 3;          ///< ... sharpened by unsharp masking at this many sigmas
  double deblur_amount = 3;               ///< ... and this gain (rounded corners would not be cut).
  double speck_width_ratio = 0.35;        ///< Ink blobs smaller than (ratio x stroke)^2 go.
  double grid_max_width_ratio = 0.5;      ///< Grid lines are thinner than this many strokes.
  double grid_min_length_strokes = 6;     ///< ... and longer than this many stroke widths.
  double grid_min_stroke_width_px = 4;    ///< Thinner strokes cannot be told from lines.
  double thin_piece_strokes = 0.4;        ///< Ink never this thick (x stroke) is a line.
  double grid_remnant_width_ratio = 0.7;  ///< After a grid: blobs below (ratio x stroke)^2 go.
  double character_max_span_ratio = 1.6;  ///< A character spans at most this many sizes.
  double character_min_ink_ratio = 0.05;  ///< Smaller ink groups than this share are marks.
};

/// The steps of the paper's II-C that both methods share: binarising, Harris corners, tangents,
/// pairing, skeleton, 15 points.
struct PaperParams {
  int harris_block_size = 3;          ///< cv::cornerHarris neighbourhood.
  int harris_aperture = 3;            ///< Sobel aperture for Harris.
  double harris_k = 0.04;             ///< Harris free parameter.
  double harris_quality = 0.01;       ///< Response threshold relative to the strongest corner.
  int harris_min_separation = 6;      ///< Contour points between two candidates, at least.
  int tangent_iota_px = 5;            ///< II-C-2 a): neighbour distance along the contour.
  double tangent_delta_px = 5;        ///< II-C-2 b): tangent segment length.
  double adjacent_radius_px = 25;     ///< II-C-3 step 3: adjacent cross-corner threshold.
  int slope_neighbour_px = 5;         ///< II-C-3 step 5: previous/following point distance.
  int min_stroke_area_px = 12;        ///< Stroke contours enclosing less ink are slivers.
  double skeleton_rho_threshold = 1;  ///< II-C-4: rho <= this scans left to right (see docs).
  int points_per_stroke = 15;         ///< II-D: 15 equidistant points.
};

/// The bridge method (docs/algorithms.md); tuned on Jun Da ranks 1-3,500 only.
struct BridgeParams {
  int corner_baseline_px = 4;             ///< Contour points either side for the turn.
  double corner_min_turn_rad = 0.6;       ///< A concave corner turns at least this much.
  int direction_baseline_px = 6;          ///< Contour points for edge directions.
  double bridge_max_distance_px = 40;     ///< Longer bridges are never built.
  double bridge_distance_scale_px = 14;   ///< One unit of penalty per this many px.
  double bridge_min_ink = 0.9;            ///< Share of a bridge that must lie on ink.
  double bridge_reversal_penalty = 0.5;   ///< Cost of reading a bridge backwards.
  double bridge_min_score = -3.0;         ///< Below this a corner stays unbridged.
  double bridge_weak_turn_rad = 0.8;      ///< A corner turning less than this ...
  double bridge_weak_corner_penalty = 3;  ///< ... costs its bridges this per radian short.
  double bridge_closing_cost = 1.0;       ///< Closing a stroke's end costs this more than going on.
  double bridge_closing_tolerance_rad = 0.5;  ///< A stroke's two sides are this near opposite.
  /// Candidates the learned check (bridge_trees.hpp) gives less are not bridged; 0: no check.
  double bridge_min_probability = 0.8;
  /// Which of the check's folds decides: -1 all (their mean); k the trees trained without the
  /// characters of fold k (core::foldOf), for benchmarks that hold a character out.
  int bridge_model_fold = -1;
  /// A lone corner this close to both corners of a bridge makes a Y junction with them.
  double y_junction_max_side_px = 8;
  bool cut_joins = true;                      ///< Cut L joins at lone corners (cutJoins).
  double join_axis_tolerance_rad = 0.75;      ///< Arms of a join run this close to the axes ...
  double join_enclosure_tolerance_rad = 0.5;  ///< ... and of a └ on a hole this close.
  double join_max_cut_px = 30;                ///< Longer cuts are not made.
  /// A piece at most this many squared stroke widths in area ...
  double crossing_blob_max_area_widths2 = 3;
  double crossing_blob_max_span_widths = 2;  ///< ... and this long ...
  int crossing_blob_min_touching = 2;        ///< ... touched by this many is a crossing.
  double tip_max_area_widths2 = 0.8;         ///< A smaller piece touching one other ...
  double tip_max_span_widths = 1.3;          ///< ... and no longer is that stroke's head or hook.
  bool rejoin_crossed = true;        ///< Join pieces a crossing cut in two (rejoinCrossedStrokes).
  double rejoin_max_gap_widths = 2;  ///< Two pieces at most this many stroke widths apart ...
  double rejoin_contact_max_turn_rad = 0.4;  ///< ... in line this closely at their contacts ...
  double rejoin_end_max_turn_rad = 0.3;      ///< ... or at their skeleton ends ...
  double rejoin_min_crossed = 0.5;           ///< ... across this share of another stroke's own ink.
  double rejoin_reach_widths = 3;            ///< A piece's direction is taken over this much of it.
};

/// Splitting strokes whose skeleton branches (bridge method).
struct BranchParams {
  bool split_branches = true;        ///< Split strokes whose skeleton branches.
  double branch_spur_widths = 2;     ///< Free skeleton branches shorter are blunt ends.
  double branch_merge_widths = 1.5;  ///< Junctions closer are one crossing.
  double branch_reach_widths = 3.5;  ///< Branch directions are taken this far out.
  double branch_max_bend_rad = 0.8;  ///< Branches bending more do not continue.
};

/// Writing direction of each skeleton (docs/algorithms.md); tuned on ranks 1-3,500 only.
struct DirectionParams {
  double direction_rise_ratio = 0.2;        ///< Rising: far end higher by this share of the run.
  double direction_thickness_ratio = 1.43;  ///< A rising stroke starts at its scan end unless
};

/// Every parameter of a decomposition, by stage; the defaults are the paper's where it gives
/// one (docs/algorithms.md). decompose/params.hpp names each field.
struct DecomposeParams {
  Method method = Method::kBridges;
  /// Work stops with DecomposeError once this time has passed (a server's budget per image).
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  PageParams page;
  PaperParams paper;
  BridgeParams bridges;
  BranchParams branches;
  DirectionParams direction;
};

/// Input could not be decomposed (not an image, too large, blank); message says why.
class DecomposeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws DecomposeError naming the step when params.deadline has passed; callers that add
/// work of their own to a decomposition check the same deadline with it.
void checkDeadline(const DecomposeParams& params, const char* step);

/// Maps working-frame coordinates (160 x 160) back to input pixels: input = p * scale + offset.
struct FrameTransform {
  double scale = 1;
  cv::Point2d offset{0, 0};
  cv::Point2d toInput(cv::Point2d working) const { return working * scale + offset; }
};

/// One closed boundary of the ink, points 8-connected and ordered clockwise on screen
/// (ink on the right hand when walking it); starts at its rightmost point.
struct Contour {
  std::vector<cv::Point> points;
  bool is_hole = false;  ///< Boundary of a hole inside a component.
};

/// A point on a contour: which contour, which index.
struct ContourIndex {
  int contour = 0;
  int index = 0;
  bool operator==(const ContourIndex&) const = default;
};

/// A Harris candidate snapped to the contour, with the tangent test's verdict (II-C-2).
struct CornerCandidate {
  ContourIndex at;
  cv::Point position;
  double response = 0;
  cv::Point2d tangent_end_previous;   ///< k_previous
  cv::Point2d tangent_end_following;  ///< k_following
  bool is_cross_corner = false;       ///< Both tangent ends fall inside the ink.
};

/// A link between two real cross-corners used to cut the ink (II-C-3, Table I).
struct CornerLink {
  int from = 0;  ///< Index into DecompositionResult::cross_corners.
  int to = 0;
  std::string rule;  ///< "pair" (|chi| = 2), "slope" (|chi| = 4), "extremes" (|chi| > 4), ...
};

/// One decomposed stroke; working-frame data plus input-pixel data for the contract.
struct Stroke {
  std::vector<cv::Point> contour_working;     ///< Closed stroke contour, working frame.
  cv::Mat mask_working;                       ///< CV_8U 0/255, working frame.
  cv::Mat mask_input;                         ///< CV_8U 0/255, input frame (W x H).
  std::vector<cv::Point2d> skeleton_working;  ///< Ordered from where the brush starts.
  std::vector<cv::Point2d> skeleton_input;
  std::vector<double> width_input;          ///< Stroke width at each skeleton point (px).
  std::vector<cv::Point2d> points_input;    ///< points_per_stroke equidistant points.
  std::vector<cv::Point2d> representation;  ///< Eq. 5: start, then deltas (input px).
};

/// Everything the decomposition computed, stage by stage.
struct DecompositionResult {
  cv::Size input_size;
  FrameTransform transform;
  cv::Mat binary_input;    ///< CV_8U ink = 255, input frame.
  cv::Mat binary_working;  ///< CV_8U ink = 255, working frame.
  std::vector<Contour> contours;
  std::vector<CornerCandidate> candidates;  ///< Clockwise along each contour.
  std::vector<ContourIndex> cross_corners;  ///< Real cross-corners, numbered as in step 2.
  std::vector<CornerLink> links;
  std::vector<Stroke> strokes;  ///< Traversal order; order::orderStrokes sorts them.
  int hole_count = 0;
  double page_skew_rad = 0;  ///< Page::skew_rad of the photo it came from (0: none read).
};

/// A photographed page made ready for decomposition, in the input's pixel frame.
struct Page {
  cv::Mat ink_grey;        ///< CV_8U: lighting evened out, paper (and removed lines, specks) 255.
  cv::Mat ink;             ///< CV_8U ink = 255.
  double threshold = 128;  ///< Ink is ink_grey <= threshold.
  double stroke_width_px = 0;  ///< Typical stroke width.
  int grid_lines = 0;          ///< Grid line segments found and removed.
  /// How far the grid is turned from the image's axes (radians, image frame: positive turns
  /// x towards y; the median over its segments); 0 without a grid.
  double skew_rad = 0;
  double edge_blur_px = 0;           ///< Gaussian sigma of the ink's edges before sharpening.
  std::vector<cv::Rect> characters;  ///< Ink boxes in reading order (rows, left to right).
};

/// Cleans a photo (lighting, coloured and thin grid lines, specks) and finds its characters.
Page preparePage(const cv::Mat& image, const DecomposeParams& params = {});

/// Character boxes in a binary page: rows, then columns, joined while they fit one character.
std::vector<cv::Rect> findCharacters(const cv::Mat& ink, const DecomposeParams& params = {});

/// Every character of an image, each decomposed on its own, in reading order; all frames
/// are the input's. Characters that cannot be decomposed are left out; throws
/// DecomposeError when none can.
struct PageDecomposition {
  Page page;
  std::vector<DecompositionResult> characters;
  std::vector<cv::Rect> boxes;  ///< Ink box of each decomposed character (input pixels).
};
PageDecomposition decomposePage(const cv::Mat& image, const DecomposeParams& params = {});

/// Decodes an image file's bytes (PNG, JPEG, BMP, TIFF, WebP) to 8-bit grey or BGR (colour
/// is kept: it tells a red practice grid from black ink); throws DecomposeError.
cv::Mat decodeImage(const std::vector<unsigned char>& bytes, const DecomposeParams& params = {});

/// Reads and decodes an image file; throws DecomposeError naming the file.
cv::Mat loadImage(const std::filesystem::path& path, const DecomposeParams& params = {});

/// Decomposes an image holding one character (8/16-bit grey, BGR or BGRA); the bridge
/// method cleans it as a photo first (preparePage). Throws DecomposeError.
DecompositionResult decompose(const cv::Mat& image, const DecomposeParams& params = {});

/// Draws contour, real cross-corners and strokes in colours over the input (BGR).
cv::Mat renderOverlay(const cv::Mat& image, const DecompositionResult& result);
/// The same for every character of a page at once.
cv::Mat renderOverlay(const cv::Mat& image, const std::vector<DecompositionResult>& characters);

}  // namespace shufa::decompose
