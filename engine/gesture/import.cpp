// importFile(): one entry point for every gesture file, chosen by extension and, where two
// formats share one (.csv, .json), by content.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "gesture/gesture.hpp"

namespace shufa::gesture {
namespace {

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

/// MSRC-12 is space separated numbers; a point list has a comma-separated header (or starts
/// with a "#" directive).
bool isPointListCsv(const std::string& text) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos) continue;
    return line[first] == '#' || line.find(',') != std::string::npos;
  }
  return false;
}

bool isPointerRecording(const std::string& text) {
  // Unparsable text goes to readPointsJson, whose error names the line of the fault.
  const auto value = nlohmann::json::parse(text, nullptr, false);
  return value.is_object() && value.contains("events");
}

}  // namespace

Trajectory importFile(const std::string& path, const GestureParams& params) {
  const std::string ext = lowerExtension(path);
  if (ext != ".csv" && ext != ".skeleton" && ext != ".bvh" && ext != ".json") {
    throw GestureError(path, 0,
                       "unknown extension '" + ext + "' (expected .csv, .skeleton, .bvh, .json)");
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) throw GestureError(path, 0, "cannot open file");
  std::ostringstream buffer;
  buffer << file.rdbuf();
  const std::string text = buffer.str();
  std::istringstream in(text);
  if (ext == ".csv") {
    if (isPointListCsv(text)) return readPointsCsv(in, path);
    return writingMotion(readMsrc12(in, path), params, path);
  }
  if (ext == ".skeleton") return writingMotion(readNtuSkeleton(in, path), params, path);
  if (ext == ".bvh") return writingMotion(readBvh(in, path), params, path);
  if (isPointerRecording(text)) return readPointerEvents(in, path);
  return readPointsJson(in, path);
}

}  // namespace shufa::gesture
