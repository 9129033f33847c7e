// result.json (README, docs/cli.md): the stages and labeled strokes of a decomposed
// character as JSON, shared by `shufa decompose` and the server.
#pragma once

#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "decompose/decompose.hpp"
#include "learn/classify.hpp"

namespace shufa::pipeline {

/// Turns a file name ("binary.png", "stroke_000.png") into what the JSON refers to: the name
/// itself for files beside result.json, a URL for the server.
using FileReference = std::function<std::string(const std::string& file_name)>;

/// PREFIXstroke_NNN.png, the mask file of a stroke.
std::string maskFileName(const std::string& prefix, size_t stroke);

/// The "strokes" list: index, mask, contour, skeleton, width, points, representation, and
/// label/type/confidence from `predictions` (null where there is none). Input pixels.
nlohmann::json strokesJson(const decompose::DecompositionResult& result,
                           const std::vector<learn::Prediction>& predictions,
                           const std::string& prefix, const FileReference& reference);

/// The "stages" object: binary image, working frame, contours, candidates, cross-corners,
/// links, holes.
nlohmann::json stagesJson(const decompose::DecompositionResult& result,
                          const FileReference& reference);

/// The prefix of character c's mask files: "" for the first (the single-character names of
/// the contract), "char_C_" for the others.
std::string characterPrefix(size_t character);

/// result.json without "method" and "order": "input", "overlay" (overlay.png), the first
/// character's "strokes" and "stages", every character's box and strokes in "characters", and
/// "page" facts. `predictions` holds one list per character (may be shorter).
nlohmann::json pageJson(const decompose::PageDecomposition& page,
                        const std::vector<std::vector<learn::Prediction>>& predictions,
                        const FileReference& reference);

/// What the server reads back from a stored result.json: the input's size, each character's
/// box, and the classifier features of the first character's strokes (the ones teachers
/// label) by stroke index. Parts a document lacks stay empty, as in files stored before they
/// were recorded.
struct StoredReading {
  cv::Size input_px;
  std::vector<cv::Rect2d> boxes_px;
  std::map<int, std::vector<double>> features_by_stroke;
};

/// Reads `document` (pageJson, with encodeReading's "features"). Throws DecomposeError when a
/// part it holds has the wrong shape.
StoredReading storedReadingOf(const nlohmann::json& document);

}  // namespace shufa::pipeline
