// shufa style build: the shipped styles from the corpus; shufa style show: what a style
// holds; shufa gesture import: a recorded gesture stored as a style's stroke of a type.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "corpus/corpus.hpp"
#include "eval/style_data.hpp"
#include "gesture/gesture.hpp"
#include "style/style.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kStyleUsage =
    "usage: shufa style build --out DIR [--top N] [--threads N]\n"
    "       shufa style show NAME|FILE [--styles-dir DIR]\n"
    "  build: writes DIR/kai-mean.json (each type's mean ground-truth median of the top N\n"
    "         characters, default 3500) and DIR/kai-bold.json (derived from it: sheared,\n"
    "         wider, broader pen)\n"
    "  show:  the types a style holds and where each stroke came from\n";

constexpr const char* kGestureUsage =
    "usage: shufa gesture import FILE --style NAME --type TYPE [--styles-dir DIR]\n"
    "                            [--extent E]\n"
    "  Reads a gesture (Kinect v1 MSRC-12 .csv, Kinect v2 / NTU .skeleton, .bvh, CSV or JSON\n"
    "  points, browser Pointer Events .json), finds the writing motion and stores it as the\n"
    "  stroke of TYPE (a cnchar name such as 横 or 横折, or horizontal, vertical,\n"
    "  left-falling, right-falling, point) in style NAME: DIR/NAME.json, started from the\n"
    "  built-in style of that name when DIR has none. DIR: --styles-dir, else\n"
    "  $SHUFA_STYLES_DIR, else ./styles.\n"
    "  --extent E  the size of a character in the gesture's units (default: the stroke is\n"
    "              scaled to the size of the same type in kai-mean)\n";

int styleBuild(const std::vector<std::string>& words) {
  std::string out;
  int top_n = 3500, threads = 2;
  for (size_t i = 1; i + 1 < words.size(); i += 2) {
    if (words[i] == "--out") {
      out = words[i + 1];
    } else if (words[i] == "--top" || words[i] == "--threads") {
      (words[i] == "--top" ? top_n : threads) = requirePositiveInt(words[i], words[i + 1]);
    } else {
      throw std::invalid_argument("unknown option '" + words[i] + "'");
    }
  }
  if (words.size() % 2 == 0) throw std::invalid_argument("an option without its value");
  if (out.empty()) throw std::invalid_argument("--out DIR is required");
  if (top_n > 3500) throw std::invalid_argument("--top at most 3500");
  const corpus::Corpus corpus(corpus::defaultSources());
  const style::Style mean = eval::meanCorpusStyle(corpus, top_n, threads);
  const style::Style bold = eval::derivedStyle(mean, "kai-bold", 0.21, 1.15, 1.6);
  fs::create_directories(out);
  for (const auto* s : {&mean, &bold}) {
    style::writeStyle(*s, (fs::path(out) / (s->name + ".json")).string());
    std::printf("wrote %s (%zu stroke types)\n", (fs::path(out) / (s->name + ".json")).c_str(),
                s->strokes.size());
  }
  return 0;
}

int styleShow(const std::vector<std::string>& words) {
  if (words.size() != 2 && !(words.size() == 4 && words[2] == "--styles-dir")) {
    throw std::invalid_argument("style show takes NAME|FILE [--styles-dir DIR]");
  }
  const fs::path path =
      style::findStyleFile(words[1], style::userStylesDir(words.size() == 4 ? words[3] : ""));
  const style::Style s = style::readStyle(path.string());
  std::printf("%s (%s): %s\n", s.name.c_str(), path.c_str(), s.description.c_str());
  for (const auto& [type, stroke] : s.strokes) {
    std::printf("  %-12s %zu points, %s\n", type.c_str(), stroke.points.size(),
                stroke.source.c_str());
  }
  return 0;
}

}  // namespace

int runStyle(int argc, char** argv) {
  const std::vector<std::string> words(argv + 1, argv + argc);
  if (words.empty() || words[0] == "--help" || words[0] == "-h") {
    (words.empty() ? std::cerr : std::cout) << kStyleUsage;
    return words.empty() ? 2 : 0;
  }
  try {
    if (words[0] == "build") return styleBuild(words);
    if (words[0] == "show") return styleShow(words);
    throw std::invalid_argument("unknown style command '" + words[0] + "' (build or show)");
  } catch (const std::invalid_argument& error) {
    std::cerr << "shufa style: " << error.what() << "\n";
    return 2;
  }
}

int runGesture(int argc, char** argv) {
  const std::vector<std::string> words(argv + 1, argv + argc);
  if (words.empty() || words[0] == "--help" || words[0] == "-h") {
    (words.empty() ? std::cerr : std::cout) << kGestureUsage;
    return words.empty() ? 2 : 0;
  }
  std::string file, name, type, dir;
  double extent = 0;
  try {
    if (words[0] != "import")
      throw std::invalid_argument("unknown gesture command '" + words[0] + "' (import)");
    for (size_t i = 1; i < words.size(); ++i) {
      if (words[i].rfind("--", 0) != 0) {
        if (!file.empty()) throw std::invalid_argument("one gesture file at a time");
        file = words[i];
        continue;
      }
      if (i + 1 >= words.size()) throw std::invalid_argument(words[i] + " needs a value");
      const std::string& value = words[++i];
      if (words[i - 1] == "--style") {
        name = value;
      } else if (words[i - 1] == "--type") {
        type = value;
      } else if (words[i - 1] == "--styles-dir") {
        dir = value;
      } else if (words[i - 1] == "--extent") {
        extent = requirePositiveNumber("--extent", value);
      } else {
        throw std::invalid_argument("unknown option '" + words[i - 1] + "'");
      }
    }
    if (file.empty() || name.empty() || type.empty()) {
      throw std::invalid_argument("FILE, --style NAME and --type TYPE are required");
    }
    if (!style::isValidStyleName(name)) {
      throw std::invalid_argument("style name '" + name + "' is not letters, digits, '-' or '_'");
    }
    const auto& known = style::knownTypes();
    if (std::find(known.begin(), known.end(), type) == known.end()) {
      throw std::invalid_argument("unknown stroke type '" + type + "'");
    }
  } catch (const std::exception& error) {
    std::cerr << "shufa gesture: " << error.what() << "\n";
    return 2;
  }
  dir = style::userStylesDir(dir);
  const gesture::Trajectory trajectory = gesture::importFile(file);
  const std::vector<cv::Point2d> path = gesture::planarPath(trajectory);
  const style::Style s = style::storeDemonstratedStroke(
      dir, name, type, path, extent,
      fs::path(file).filename().string() + " (" + trajectory.source + ")");
  const fs::path target = fs::path(dir) / (name + ".json");
  std::printf("stored %s as %s in %s (%zu samples, %zu stroke types)\n", file.c_str(), type.c_str(),
              target.c_str(), trajectory.samples.size(), s.strokes.size());
  return 0;
}

}  // namespace shufa::cli
