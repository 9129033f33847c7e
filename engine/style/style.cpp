#include "style/style.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "core/polyline.hpp"
#include "core/resources.hpp"
#include "core/vocabulary.hpp"

namespace shufa::style {
namespace {

constexpr int kPoints = 15;

// Folded strokes as the primitives a person writes them with, in order. "hook", "hook-up"
// and "rise" stand for the short flicks when a style has no stroke of their own.
const std::map<std::string, std::vector<std::string>>& composition() {
  static const std::map<std::string, std::vector<std::string>> table = {
      {"横折", {"横", "竖"}},
      {"横撇", {"横", "撇"}},
      {"横钩", {"横", "hook"}},
      {"竖钩", {"竖", "hook"}},
      {"竖提", {"竖", "提"}},
      {"竖弯", {"竖", "横"}},
      {"竖弯钩", {"竖", "横", "hook-up"}},
      {"竖折", {"竖", "横"}},
      {"竖折折", {"竖", "横", "竖"}},
      {"竖折撇", {"竖", "横", "撇"}},
      {"撇折", {"撇", "提"}},
      {"撇点", {"撇", "点"}},
      {"横折钩", {"横", "竖", "hook"}},
      {"横折提", {"横", "竖", "提"}},
      {"横折弯", {"横", "竖", "横"}},
      {"横折折", {"横", "竖", "横"}},
      {"横折折折", {"横", "竖", "横", "竖"}},
      {"横斜钩", {"横", "捺", "hook-up"}},
      {"斜钩", {"捺", "hook-up"}},
      {"卧钩", {"捺", "hook-up"}},
      {"弯钩", {"竖", "hook"}},
      {"竖折折钩", {"竖", "横", "竖", "hook"}},
      {"横折折撇", {"横", "竖", "横", "撇"}},
      {"横折折折钩", {"横", "撇", "竖", "hook"}},
      {"横撇弯钩", {"横", "撇", "竖", "hook"}},
      {"提", {"rise"}},
      {"点2", {"点"}},
  };
  return table;
}

StyleStroke flick(cv::Point2d end) {
  StyleStroke s;
  for (int i = 0; i < kPoints; ++i) s.points.push_back(end * (i / double(kPoints - 1)));
  s.source = "built-in flick";
  return s;
}

/// The style's own stroke for a type, by its name, either half of a double name, or its
/// five-class name.
std::optional<StyleStroke> ownStroke(const Style& style, const std::string& type) {
  if (auto it = style.strokes.find(type); it != style.strokes.end()) return it->second;
  for (const auto& [name, stroke] : style.strokes) {
    const auto bar = name.find('|');
    if (bar != std::string::npos && (name.substr(0, bar) == type || name.substr(bar + 1) == type)) {
      return stroke;
    }
  }
  // A primitive under its other name: horizontal for 横, 横 for horizontal.
  if (const auto five = core::paperClassOf(type)) {
    for (const std::string& name : {*five, core::primitiveOf(*five)}) {
      if (auto own = style.strokes.find(name); own != style.strokes.end()) return own->second;
    }
  }
  if (type == "hook") return flick({-0.05, -0.05});
  if (type == "hook-up") return flick({0, -0.06});
  if (type == "rise") return flick({0.15, -0.08});
  return std::nullopt;
}

/// Parts joined end to start, then resampled to 15 points.
StyleStroke joined(const std::vector<StyleStroke>& parts, const std::string& source) {
  std::vector<cv::Point2d> path;
  std::vector<double> width;
  cv::Point2d at(0, 0);
  bool widths = true;
  for (const auto& part : parts) {
    for (size_t i = path.empty() ? 0 : 1; i < part.points.size(); ++i) {
      path.push_back(at + part.points[i]);
      if (part.width.size() == part.points.size()) width.push_back(part.width[i]);
    }
    widths = widths && part.width.size() == part.points.size();
    at += part.points.back();
  }
  StyleStroke stroke;
  stroke.points = core::resampleEquidistant(path, kPoints);
  if (widths && width.size() == path.size()) {
    for (int i = 0; i < kPoints; ++i) {
      stroke.width.push_back(width[std::lround(i * (width.size() - 1) / double(kPoints - 1))]);
    }
  }
  stroke.source = source;
  return stroke;
}

std::vector<std::string> halves(const std::string& type) {
  const auto bar = type.find('|');
  if (bar == std::string::npos) return {type};
  return {type.substr(0, bar), type.substr(bar + 1)};
}

}  // namespace

const std::vector<std::string>& knownTypes() {
  static const std::vector<std::string> types = [] {
    std::vector<std::string> all = core::paperClasses();
    for (const auto& five : core::paperClasses()) all.push_back(core::primitiveOf(five));
    all.insert(all.end(),
               {"横撇|横钩", "斜钩|卧钩", "横折折|横折弯", "横折折折钩|横撇弯钩", "竖折撇|竖折折"});
    for (const auto& [type, parts] : composition()) all.push_back(type);
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    return all;
  }();
  return types;
}

std::string builtinStylesDir() {
  return core::resourcePath("SHUFA_STYLES_BUILTIN", "assets/styles").string();
}

std::string userStylesDir(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* dir = std::getenv("SHUFA_STYLES_DIR"); dir && *dir) return dir;
  return "styles";
}

std::string findStyleFile(const std::string& name_or_file, const std::string& user_dir) {
  if (isValidStyleName(name_or_file)) {
    for (const auto& dir : {user_dir, builtinStylesDir()}) {
      const std::filesystem::path candidate = std::filesystem::path(dir) / (name_or_file + ".json");
      if (!dir.empty() && std::filesystem::exists(candidate)) return candidate.string();
    }
  }
  return name_or_file;
}

bool isValidStyleName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  }
  return true;
}

nlohmann::json toJson(const Style& style) {
  nlohmann::json strokes = nlohmann::json::object();
  auto rounded = [](double v) { return std::round(v * 1e5) / 1e5; };
  for (const auto& [type, stroke] : style.strokes) {
    nlohmann::json points = nlohmann::json::array();
    for (const auto& p : stroke.points) points.push_back({rounded(p.x), rounded(p.y)});
    nlohmann::json width = nlohmann::json::array();
    for (double w : stroke.width) width.push_back(rounded(w));
    strokes[type] = {{"points", points}, {"width", width}, {"source", stroke.source}};
  }
  return {{"name", style.name},
          {"description", style.description},
          {"units", "character"},
          {"strokes", strokes}};
}

Style fromJson(const nlohmann::json& json, const std::string& origin) {
  auto fail = [&](const std::string& why) { return StyleError(origin + ": " + why); };
  if (!json.is_object()) throw fail("a style is a JSON object");
  Style style;
  if (!json.contains("name") || !json["name"].is_string()) throw fail("no \"name\" string");
  style.name = json["name"];
  if (!isValidStyleName(style.name)) {
    throw fail("name '" + style.name + "' is not letters, digits, '-' or '_' (at most 64)");
  }
  auto optionalString = [&](const nlohmann::json& object, const char* key) {
    if (!object.contains(key)) return std::string();
    if (!object[key].is_string()) throw fail(std::string("\"") + key + "\" is not a string");
    return object[key].get<std::string>();
  };
  style.description = optionalString(json, "description");
  if (const std::string units = optionalString(json, "units");
      !units.empty() && units != "character") {
    throw fail("units must be \"character\" (1 = a character's extent)");
  }
  if (!json.contains("strokes") || !json["strokes"].is_object())
    throw fail("no \"strokes\" object");
  for (const auto& [type, value] : json["strokes"].items()) {
    const std::string where = "stroke '" + type + "': ";
    if (!value.is_object() || !value.contains("points") || !value["points"].is_array()) {
      throw fail(where + "no \"points\" array");
    }
    StyleStroke stroke;
    for (const auto& p : value["points"]) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) {
        throw fail(where + "a point is not [x, y]");
      }
      const cv::Point2d point(p[0].get<double>(), p[1].get<double>());
      if (!std::isfinite(point.x) || !std::isfinite(point.y) || std::abs(point.x) > 10 ||
          std::abs(point.y) > 10) {
        throw fail(where + "a point lies beyond 10 character sizes");
      }
      stroke.points.push_back(point);
    }
    if (stroke.points.size() < 2) throw fail(where + "needs at least 2 points");
    if (stroke.points.front() != cv::Point2d(0, 0)) throw fail(where + "must start at [0, 0]");
    if (value.contains("width") && !value["width"].is_array())
      throw fail(where + "\"width\" is not an array");
    if (value.contains("width")) {
      for (const auto& w : value["width"]) {
        if (!w.is_number() || !(w.get<double>() >= 0) || w.get<double>() > 1) {
          throw fail(where + "a width is not a number in 0..1");
        }
        stroke.width.push_back(w.get<double>());
      }
      if (!stroke.width.empty() && stroke.width.size() != stroke.points.size()) {
        throw fail(where + "has " + std::to_string(stroke.width.size()) + " widths for " +
                   std::to_string(stroke.points.size()) + " points");
      }
    }
    stroke.source = optionalString(value, "source");
    style.strokes[type] = std::move(stroke);
  }
  return style;
}

Style readStyle(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw StyleError(path + ": cannot open the style file");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& error) {
    throw StyleError(path + ": not JSON (" + std::string(error.what()) + ")");
  }
  return fromJson(json, path);
}

namespace {

/// fsync on a file or directory; false when it cannot be opened or synced.
bool syncToDisk(const std::filesystem::path& path, bool directory) {
  const int fd = ::open(path.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) return false;
  const bool synced = ::fsync(fd) == 0;
  return ::close(fd) == 0 && synced;
}

}  // namespace

void writeStyle(const Style& style, const std::string& path) {
  // Never write a file that readStyle would refuse.
  fromJson(toJson(style), path);
  const std::filesystem::path target(path);
  // Text as the file will hold it, made before any file exists (invalid UTF-8 in a source,
  // such as a file name, is replaced rather than refused); one line per field of a stroke,
  // so that a person can find and edit a stroke.
  const auto text = [](const nlohmann::json& value) {
    return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  };
  const nlohmann::json json = toJson(style);
  std::ostringstream content;
  content << "{\n  \"name\": " << text(json["name"])
          << ",\n  \"description\": " << text(json["description"])
          << ",\n  \"units\": \"character\",\n  \"strokes\": {";
  bool first = true;
  for (const auto& [type, stroke] : json["strokes"].items()) {
    content << (first ? "\n" : ",\n") << "    " << text(nlohmann::json(type)) << ": {\n"
            << "      \"source\": " << text(stroke["source"]) << ",\n"
            << "      \"points\": " << stroke["points"].dump() << ",\n"
            << "      \"width\": " << stroke["width"].dump() << "\n    }";
    first = false;
  }
  content << "\n  }\n}\n";
  std::random_device seed;
  const std::filesystem::path temporary =
      target.string() + ".tmp" + std::to_string(seed() % 1000000);
  {
    std::ofstream out(temporary);
    out << content.str();
    out.close();
    // The bytes reach the disk before the new name does: a power cut leaves the old file or
    // the new one, never an empty one.
    if (!out || !syncToDisk(temporary, false)) {
      std::filesystem::remove(temporary);
      throw StyleError(path + ": cannot write the style file");
    }
  }
  std::error_code error;
  std::filesystem::rename(temporary, target, error);
  if (error) {
    std::filesystem::remove(temporary);
    throw StyleError(path + ": cannot write the style file (" + error.message() + ")");
  }
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : ".";
  if (!syncToDisk(dir, true))
    throw StyleError(path + ": cannot make the new style file durable (fsync of " + dir.string() +
                     ")");
}

StyleStroke strokeFromPath(const std::vector<cv::Point2d>& path, double extent,
                           const std::string& source) {
  if (path.size() < 2) throw StyleError(source + ": a stroke needs at least 2 points");
  if (!(extent > 0)) throw StyleError(source + ": the character extent must be positive");
  StyleStroke stroke;
  for (const auto& p : core::resampleEquidistant(path, kPoints)) {
    stroke.points.push_back((p - path.front()) / extent);
  }
  stroke.source = source;
  return stroke;
}

namespace {

/// The style's own stroke, else one composed of its parts; a part is found the same way (提
/// in 撇折 is the rise flick when the style has no 提), `depth` bounding the recursion.
std::optional<StyleStroke> strokeOrComposed(const Style& style, const std::string& type,
                                            int depth) {
  if (auto own = ownStroke(style, type)) return own;
  if (depth == 0) return std::nullopt;
  for (const std::string& half : halves(type)) {
    auto it = composition().find(half);
    if (it == composition().end()) continue;
    std::vector<StyleStroke> parts;
    for (const std::string& part : it->second) {
      auto stroke = strokeOrComposed(style, part, depth - 1);
      if (!stroke) break;
      parts.push_back(*stroke);
    }
    if (parts.size() == it->second.size()) return joined(parts, "composed: " + half);
  }
  return std::nullopt;
}

}  // namespace

std::optional<StyleStroke> strokeFor(const Style& style, const std::string& type) {
  return strokeOrComposed(style, type, 2);
}

namespace {

double extentOf(const std::vector<cv::Point2d>& points) {
  cv::Point2d low = points.front(), high = points.front();
  for (const auto& p : points) {
    low = {std::min(low.x, p.x), std::min(low.y, p.y)};
    high = {std::max(high.x, p.x), std::max(high.y, p.y)};
  }
  return std::max(high.x - low.x, high.y - low.y);
}

}  // namespace

Style storeDemonstratedStroke(const std::string& dir, const std::string& name,
                              const std::string& type, const std::vector<cv::Point2d>& path,
                              double extent, const std::string& source) {
  if (!isValidStyleName(name)) throw StyleError("'" + name + "' is not a style name");
  const auto& known = knownTypes();
  if (std::find(known.begin(), known.end(), type) == known.end()) {
    throw StyleError("unknown stroke type '" + type + "'");
  }
  if (path.size() < 2) throw StyleError("a demonstrated stroke needs at least 2 points");
  if (!(extent >= 0) || !std::isfinite(extent)) throw StyleError("the extent must be >= 0");
  const std::filesystem::path builtin_dir = builtinStylesDir();
  if (extent == 0) {
    double typical = 0.5;
    const auto mean = builtin_dir / "kai-mean.json";
    if (std::filesystem::exists(mean)) {
      if (const auto stroke = strokeFor(readStyle(mean.string()), type)) {
        typical = std::max(0.05, extentOf(stroke->points));
      }
    }
    extent = std::max(1e-9, extentOf(path)) / typical;
  }
  const std::filesystem::path target = std::filesystem::path(dir) / (name + ".json");
  Style style;
  if (std::filesystem::exists(target)) {
    style = readStyle(target.string());
  } else if (const auto builtin = builtin_dir / (name + ".json");
             std::filesystem::exists(builtin)) {
    style = readStyle(builtin.string());
  } else {
    style.name = name;
    style.description = "Strokes demonstrated by gestures.";
  }
  style.strokes[type] = strokeFromPath(path, extent, source);
  std::filesystem::create_directories(dir);
  writeStyle(style, target.string());
  return style;
}

Style forgetDemonstratedStroke(const std::string& dir, const std::string& name,
                               const std::string& type) {
  if (!isValidStyleName(name)) throw StyleError("'" + name + "' is not a style name");
  const std::filesystem::path target = std::filesystem::path(dir) / (name + ".json");
  if (!std::filesystem::exists(target)) throw StyleError("no style '" + name + "' in " + dir);
  Style style = readStyle(target.string());
  const auto builtin = std::filesystem::path(builtinStylesDir()) / (name + ".json");
  std::optional<StyleStroke> shipped;
  if (std::filesystem::exists(builtin)) {
    const Style original = readStyle(builtin.string());
    if (const auto found = original.strokes.find(type); found != original.strokes.end())
      shipped = found->second;
  }
  if (shipped) {
    style.strokes[type] = *shipped;
  } else {
    style.strokes.erase(type);
  }
  writeStyle(style, target.string());
  return style;
}

}  // namespace shufa::style
