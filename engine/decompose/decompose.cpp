// The paper's pipeline end to end, and the overlay that shows its stages.
#include "decompose/decompose.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/polyline.hpp"
#include "decompose/geometry.hpp"
#include "decompose/steps.hpp"
#include "math/mask_box.hpp"

namespace shufa::decompose {
namespace {

std::vector<cv::Point2d> toInputFrame(const std::vector<cv::Point2d>& working,
                                      const FrameTransform& transform) {
  std::vector<cv::Point2d> input;
  input.reserve(working.size());
  for (const auto& p : working) input.push_back(transform.toInput(p));
  return input;
}

// The stroke contour drawn again at input resolution, so that masks of a large photo are
// as sharp as its ink rather than a blown-up 160 x 160 mask.
cv::Mat maskInInputFrame(const std::vector<cv::Point>& contour_working,
                         const DecompositionResult& result) {
  std::vector<cv::Point> contour_input;
  for (const auto& p : contour_working) {
    const cv::Point2d q = result.transform.toInput(cv::Point2d(p.x, p.y));
    contour_input.emplace_back(static_cast<int>(std::lround(q.x)),
                               static_cast<int>(std::lround(q.y)));
  }
  // Contour points are boundary pixel centres of the working frame: half a working pixel
  // of ink (and rounding) lies beyond them.
  const int grow_px = std::max(1, static_cast<int>(std::lround(result.transform.scale / 2)));
  return fillStroke(contour_input, result.binary_input, grow_px);
}

}  // namespace

void checkDeadline(const DecomposeParams& params, const char* step) {
  if (std::chrono::steady_clock::now() > params.deadline)
    throw DecomposeError(std::string("decomposition ran out of time (while ") + step +
                         "): crop the image to its characters or scale it down");
}

const char* methodName(Method method) { return method == Method::kBridges ? "bridges" : "paper"; }

Method parseMethod(const std::string& name) {
  if (name == "paper") return Method::kPaper;
  if (name == "bridges") return Method::kBridges;
  throw DecomposeError("unknown method '" + name + "' (available: bridges, paper)");
}

namespace {

void checkInput(const cv::Mat& image, const DecomposeParams& params) {
  if (image.empty()) throw DecomposeError("empty image");
  if (image.total() / 1e6 > params.page.max_input_megapixels) {
    throw DecomposeError("image has " + std::to_string(image.total()) + " pixels, above the limit");
  }
}

/// Each walked stroke outline with its mask; a mask whose skeleton branches (bridge method)
/// becomes one piece per branch, outlined by its largest contour.
std::vector<StrokePiece> strokePieces(std::vector<std::vector<cv::Point>> outlines,
                                      const cv::Mat& binary, const DecomposeParams& params) {
  std::vector<StrokePiece> pieces;
  const bool split = params.method == Method::kBridges && params.branches.split_branches;
  for (auto& contour : outlines) {
    cv::Mat mask = fillStroke(contour, binary);
    const std::vector<cv::Mat> parts =
        split ? splitBranches(mask, params) : std::vector<cv::Mat>{mask};
    if (parts.size() == 1) {
      pieces.push_back({std::move(contour), mask});
      continue;
    }
    for (const cv::Mat& part : parts) {
      std::vector<cv::Point> outline = largestOutline(part);
      if (!outline.empty()) pieces.push_back({std::move(outline), part});
    }
  }
  return pieces;
}

/// Pieces too small to be strokes that the walk cut out of real ones: a blob about a stroke
/// width across that several pieces touch is a crossing closed on its own (where three or
/// more strokes cross at nearly one point) and belongs to every stroke through it; a smaller
/// one that touches a single piece is that stroke's head or hook. Dots stand apart.
void absorbSmallPieces(std::vector<StrokePiece>& pieces, double stroke_width_px,
                       const DecomposeParams& params) {
  if (stroke_width_px <= 0) return;
  const double square_px = stroke_width_px * stroke_width_px;
  for (size_t b = 0; b < pieces.size();) {
    if (pieces[b].outline.empty()) {
      ++b;
      continue;
    }
    const cv::Mat blob = pieces[b].mask;
    const double area = cv::countNonZero(blob);
    const cv::RotatedRect box = cv::minAreaRect(pieces[b].outline);
    const double span_px = std::max(box.size.width, box.size.height);
    const bool crossing = area <= params.bridges.crossing_blob_max_area_widths2 * square_px &&
                          span_px <= params.bridges.crossing_blob_max_span_widths * stroke_width_px;
    const bool tip = area <= params.bridges.tip_max_area_widths2 * square_px &&
                     span_px <= params.bridges.tip_max_span_widths * stroke_width_px;
    std::vector<size_t> touching;
    if (crossing || tip) {
      cv::Mat grown;
      cv::dilate(blob, grown, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
      for (size_t k = 0; k < pieces.size(); ++k) {
        if (k != b && cv::countNonZero(grown & pieces[k].mask) > 0) touching.push_back(k);
      }
    }
    const int count = static_cast<int>(touching.size());
    if (!(crossing && count >= params.bridges.crossing_blob_min_touching) && !(tip && count == 1)) {
      ++b;
      continue;
    }
    for (size_t k : touching) {
      pieces[k].mask |= blob;
      pieces[k].outline = largestOutline(pieces[k].mask);
    }
    pieces.erase(pieces.begin() + static_cast<long>(b));
  }
}

/// Everything after binarization, for one character.
DecompositionResult decomposeInk(const cv::Mat& grey, cv::Mat binary_input, double threshold,
                                 const DecomposeParams& params) {
  DecompositionResult result;
  result.input_size = grey.size();
  result.binary_input = std::move(binary_input);
  const WorkingFrame frame = toWorkingFrame(grey, result.binary_input, threshold, params);
  result.binary_working = frame.binary;
  result.transform = frame.transform;
  if (cv::countNonZero(frame.binary) == 0) throw DecomposeError("blank image: no ink found");

  result.contours = extractContours(frame.binary);
  result.hole_count = static_cast<int>(std::count_if(result.contours.begin(), result.contours.end(),
                                                     [](const Contour& c) { return c.is_hole; }));
  LinkTable table;
  if (params.method == Method::kBridges) {
    result.candidates = findConcaveCorners(result.contours, params);
    result.cross_corners = numberCrossCorners(result.candidates);
    table = matchBridges(result.cross_corners, result.contours, frame.binary, params);
    if (params.bridges.cut_joins) {
      cutJoins(result.cross_corners, table, result.contours, frame.binary, params);
    }
  } else {
    result.candidates =
        findCornerCandidates(result.contours, harrisResponse(frame.binary, params), params);
    applyTangentTest(result.candidates, result.contours, frame.binary, params);
    result.cross_corners = numberCrossCorners(result.candidates);
    table = linkCrossCorners(result.cross_corners, result.contours, params);
  }
  result.links = table.links;
  checkDeadline(params, "finding the cross-corners");

  auto pieces = strokePieces(traceStrokeContours(result.contours, result.cross_corners, table),
                             frame.binary, params);
  if (params.method == Method::kBridges) {
    const double stroke_width_px = meanStrokeWidth(frame.binary, result.contours);
    if (params.bridges.rejoin_crossed)
      rejoinCrossedStrokes(pieces, frame.binary, stroke_width_px, params);
    absorbSmallPieces(pieces, stroke_width_px, params);
  }
  for (auto& piece : pieces) {
    checkDeadline(params, "tracing the strokes");
    Stroke stroke;
    stroke.mask_working = piece.mask;
    if (cv::countNonZero(stroke.mask_working) < params.paper.min_stroke_area_px) continue;
    stroke.contour_working = std::move(piece.outline);
    stroke.mask_input = maskInInputFrame(stroke.contour_working, result);
    stroke.skeleton_working =
        scanSkeleton(stroke.mask_working, params.paper.skeleton_rho_threshold);
    stroke.skeleton_input = toInputFrame(stroke.skeleton_working, result.transform);
    stroke.width_input = widthProfile(stroke.mask_input, stroke.skeleton_input);
    if (runsBackwards(stroke.skeleton_input, stroke.width_input, params)) {
      std::reverse(stroke.skeleton_working.begin(), stroke.skeleton_working.end());
      std::reverse(stroke.skeleton_input.begin(), stroke.skeleton_input.end());
      std::reverse(stroke.width_input.begin(), stroke.width_input.end());
    }
    stroke.points_input =
        core::resampleEquidistant(stroke.skeleton_input, params.paper.points_per_stroke);
    stroke.representation = toDeltaRepresentation(stroke.points_input);
    result.strokes.push_back(std::move(stroke));
  }
  if (result.strokes.empty()) throw DecomposeError("no stroke found in the image");
  return result;
}

/// OpenCV's own failures (odd shapes it refuses) become a one-line DecomposeError.
template <typename Work>
auto reportingOpenCvErrors(Work work) {
  try {
    return work();
  } catch (const cv::Exception& error) {
    std::string message = error.err.empty() ? error.what() : error.err;
    std::replace(message.begin(), message.end(), '\n', ' ');
    throw DecomposeError("image could not be processed: " + message);
  }
}

/// The ink to decompose: a cleaned photo for the bridge method, the paper's plain Otsu
/// binarization otherwise (its characters found only when asked for).
Page inkOf(const cv::Mat& image, const DecomposeParams& params, bool find_characters) {
  checkInput(image, params);
  if (params.method == Method::kBridges && params.page.clean_photo)
    return preparePage(image, params);
  Page page;
  page.ink_grey = toGrey(image);
  page.threshold = inkThreshold(page.ink_grey);
  page.ink = binarize(page.ink_grey, page.threshold, params.page.min_component_area_px);
  if (find_characters) page.characters = findCharacters(page.ink, params);
  return page;
}

DecompositionResult decomposeImage(const cv::Mat& image, const DecomposeParams& params) {
  const Page page = inkOf(image, params, false);
  if (cv::countNonZero(page.ink) == 0) throw DecomposeError("blank image: no ink found");
  DecompositionResult result = decomposeInk(page.ink_grey, page.ink, page.threshold, params);
  result.page_skew_rad = page.skew_rad;
  return result;
}

PageDecomposition decomposePageImage(const cv::Mat& image, const DecomposeParams& params) {
  PageDecomposition result;
  result.page = inkOf(image, params, true);
  const Page& page = result.page;
  if (page.characters.empty()) throw DecomposeError("blank image: no ink found");
  // Every stroke mask is as large as the photo: bound what a page may ask for up front.
  const double mask_megapixels = static_cast<double>(page.characters.size()) *
                                 params.page.page_strokes_per_character * image.total() / 1e6;
  if (mask_megapixels > params.page.max_page_mask_megapixels) {
    throw DecomposeError("image holds " + std::to_string(page.characters.size()) +
                         " characters; at this size their masks would need about " +
                         std::to_string(static_cast<long>(mask_megapixels)) +
                         " megapixels (limit " +
                         std::to_string(static_cast<long>(params.page.max_page_mask_megapixels)) +
                         "): crop or scale the image down");
  }
  std::string first_error;
  for (const cv::Rect& box : page.characters) {
    checkDeadline(params, "decomposing the characters");
    // Each character alone on blank paper, so that its masks stay in the input frame.
    cv::Mat grey(page.ink_grey.size(), CV_8U, cv::Scalar(255));
    cv::Mat ink = cv::Mat::zeros(page.ink.size(), CV_8U);
    page.ink_grey(box).copyTo(grey(box));
    page.ink(box).copyTo(ink(box));
    try {
      result.characters.push_back(decomposeInk(grey, ink, page.threshold, params));
      result.characters.back().page_skew_rad = page.skew_rad;
      result.boxes.push_back(box);
    } catch (const DecomposeError& error) {
      if (first_error.empty()) first_error = error.what();
    }
  }
  if (result.characters.empty()) throw DecomposeError(first_error);
  return result;
}

}  // namespace

DecompositionResult decompose(const cv::Mat& image, const DecomposeParams& params) {
  return reportingOpenCvErrors([&] { return decomposeImage(image, params); });
}

PageDecomposition decomposePage(const cv::Mat& image, const DecomposeParams& params) {
  return reportingOpenCvErrors([&] { return decomposePageImage(image, params); });
}

namespace {

/// Contours, candidates, bridges, cross-corners and stroke numbers (at each stroke's start).
void drawStages(cv::Mat& canvas, const DecompositionResult& result, double zoom, int radius) {
  auto at = [&](cv::Point2d working) {
    const cv::Point2d p = result.transform.toInput(working);
    return cv::Point(static_cast<int>(std::lround((p.x + 0.5) * zoom - 0.5)),
                     static_cast<int>(std::lround((p.y + 0.5) * zoom - 0.5)));
  };
  for (const auto& contour : result.contours) {
    std::vector<cv::Point> drawn;
    for (const auto& p : contour.points) drawn.push_back(at(cv::Point2d(p.x, p.y)));
    cv::polylines(canvas, drawn, true, cv::Scalar(90, 40, 20), 1, cv::LINE_AA);
  }
  for (const auto& candidate : result.candidates) {
    const cv::Point p = at(cv::Point2d(candidate.position.x, candidate.position.y));
    cv::circle(canvas, p, radius / 2, cv::Scalar(0, 200, 255), 1, cv::LINE_AA);
  }
  auto corner_point = [&](int k) {
    const auto& c = result.cross_corners[k];
    const cv::Point p = result.contours[c.contour].points[c.index];
    return at(cv::Point2d(p.x, p.y));
  };
  for (const auto& link : result.links) {
    cv::line(canvas, corner_point(link.from), corner_point(link.to), cv::Scalar(0, 0, 200), 1,
             cv::LINE_AA);
  }
  for (size_t k = 0; k < result.cross_corners.size(); ++k) {
    cv::circle(canvas, corner_point(static_cast<int>(k)), radius, cv::Scalar(0, 0, 230), 2,
               cv::LINE_AA);
  }
  for (size_t s = 0; s < result.strokes.size(); ++s) {
    const auto& skeleton = result.strokes[s].skeleton_working;
    if (skeleton.empty()) continue;
    cv::putText(canvas, std::to_string(s), at(skeleton.front()), cv::FONT_HERSHEY_SIMPLEX,
                0.4 * radius / 3, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
}

}  // namespace

cv::Mat renderOverlay(const cv::Mat& image, const DecompositionResult& result) {
  return renderOverlay(image, std::vector<DecompositionResult>{result});
}

cv::Mat renderOverlay(const cv::Mat& image, const std::vector<DecompositionResult>& characters) {
  static const cv::Scalar kPalette[] = {
      {230, 159, 0}, {0, 114, 178},  {0, 158, 115},  {204, 121, 167}, {86, 180, 233},
      {213, 94, 0},  {240, 228, 66}, {120, 60, 160}, {0, 90, 50},     {150, 150, 30}};
  const cv::Mat grey = toGrey(image);
  const int longest = std::max(grey.cols, grey.rows);
  const double zoom = longest < 480 ? std::ceil(480.0 / longest) : 1.0;
  cv::Mat canvas;
  cv::cvtColor(grey, canvas, cv::COLOR_GRAY2BGR);
  for (const auto& result : characters) {
    for (size_t s = 0; s < result.strokes.size(); ++s) {
      // Within the stroke's box only: a photo's masks are mostly paper.
      const cv::Mat& mask = result.strokes[s].mask_input;
      const cv::Rect box = math::maskBox(mask);
      if (box.empty()) continue;
      cv::Mat region = canvas(box);
      cv::Mat blended;
      cv::addWeighted(region, 0.4,
                      cv::Mat(box.size(), canvas.type(), kPalette[s % std::size(kPalette)]), 0.6, 0,
                      blended);
      blended.copyTo(region, mask(box));
    }
  }
  if (zoom > 1) cv::resize(canvas, canvas, cv::Size(), zoom, zoom, cv::INTER_NEAREST);
  const int radius = std::max(3, static_cast<int>(longest * zoom / 100));
  for (const auto& result : characters) drawStages(canvas, result, zoom, radius);
  return canvas;
}

}  // namespace shufa::decompose
