// Styles: the robot stroke database of Section II-D. A style holds, for each stroke type, one
// demonstrated stroke (Eq. 2: a start and 14 steps, here as 15 points relative to the start)
// in character units: 1 is the extent of a character, x right, y down. Styles are JSON files
// people read and edit (docs/styles.md).
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace shufa::style {

class StyleError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One stroke of a style.
struct StyleStroke {
  std::vector<cv::Point2d> points;  ///< 15, points[0] = (0, 0), character units.
  std::vector<double> width;        ///< Pen width per point, character units; may be empty.
  std::string source;               ///< Where it came from ("corpus mean of 9188 medians", a file).
};

struct Style {
  std::string name;
  std::string description;
  std::map<std::string, StyleStroke> strokes;  ///< By type: cnchar name or five-class name.
};

/// JSON form: {"name", "description", "units": "character", "strokes": {TYPE: {"points":
/// [[x, y], ...], "width": [...], "source": "..."}}}. `origin` names the file in errors.
nlohmann::json toJson(const Style& style);
Style fromJson(const nlohmann::json& json, const std::string& origin);

/// Reads a style file; throws StyleError naming the file and what is wrong.
Style readStyle(const std::string& path);
/// Writes it whole or not at all (a temporary file renamed over the old one).
void writeStyle(const Style& style, const std::string& path);

/// A stroke made from a trajectory (any units; y down): resampled to 15 points and scaled
/// so that `extent` (the trajectory's character size in its units) becomes 1.
StyleStroke strokeFromPath(const std::vector<cv::Point2d>& path, double extent,
                           const std::string& source);

/// The stroke a style writes for a type: its own if it has one (cnchar's double names such
/// as 横撇|横钩 match either half), else, for a folded type, its primitives joined end to
/// start (横折 = 横 then 竖, ...; see kComposition in style.cpp), else the five-class
/// primitive of the type (point for 点2). nullopt when none can be made.
std::optional<StyleStroke> strokeFor(const Style& style, const std::string& type);

/// Stores a demonstrated stroke as `type` of style `name` in `dir` (dir/NAME.json, written
/// whole; a built-in style of that name is copied there first, so shipped files never
/// change): `path` (any units, y down) resampled to 15 points and sized by `extent` (a
/// character's size in the path's units) or, when 0, at the size the type has in kai-mean
/// (only the shape matters: Eq. 3-4 rescale it). Returns the updated style; throws
/// StyleError for a bad name, type or path.
Style storeDemonstratedStroke(const std::string& dir, const std::string& name,
                              const std::string& type, const std::vector<cv::Point2d>& path,
                              double extent, const std::string& source);

/// Undoes storeDemonstratedStroke for `type` of style `name` in `dir`: the stroke becomes the
/// built-in style's of that name again, or is removed when there is none. Throws StyleError
/// when dir holds no such style.
Style forgetDemonstratedStroke(const std::string& dir, const std::string& name,
                               const std::string& type);

/// Every stroke type a style may hold: cnchar's names (both halves of a double name, and
/// the double name itself) and the paper's five class names.
const std::vector<std::string>& knownTypes();

/// The built-in styles' folder ($SHUFA_STYLES_BUILTIN, else the source tree's assets/styles).
std::string builtinStylesDir();

/// The user's styles folder: `given` if not empty, else $SHUFA_STYLES_DIR, else ./styles.
std::string userStylesDir(const std::string& given);

/// Where style NAME lives: user_dir/NAME.json if there, else the built-in NAME.json if there;
/// anything that is not a plain name, or is found in neither, is taken as a file path.
std::string findStyleFile(const std::string& name_or_file, const std::string& user_dir);

/// Style names are plain: letters, digits, '-' and '_', at most 64.
bool isValidStyleName(const std::string& name);

}  // namespace shufa::style
