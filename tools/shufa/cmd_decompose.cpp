// shufa decompose IMAGE --out DIR: writes result.json, stroke masks, stage images and
// overlay.png (the contract other tools depend on; see docs/cli.md).
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "commands.hpp"
#include "decompose/decompose.hpp"
#include "learn/classify.hpp"
#include "order/order.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace shufa::decompose;

constexpr const char* kUsage =
    "usage: shufa decompose IMAGE --out DIR [--method bridges|paper] [--order model|reading]\n"
    "                       [--order-model FILE] [--classifier FILE] [--no-labels]\n"
    "  Splits the character in IMAGE (PNG, JPEG, BMP, TIFF, WebP) into strokes and writes\n"
    "  DIR/result.json, DIR/stroke_NNN.png (masks in the input's size), DIR/binary.png and\n"
    "  DIR/overlay.png. Coordinates are input pixels. --method paper runs the paper's\n"
    "  Section II-C as printed; bridges (the default) is shufa's own method. Strokes are\n"
    "  listed in writing order: by the learned order model (the default; --order-model\n"
    "  picks another file) or, with --order reading, top to bottom and left to right.\n"
    "  Every character of the image is decomposed (\"characters\" in result.json, in\n"
    "  reading order); the top-level strokes are the first character's.\n"
    "  Each stroke is named by the stroke classifier (type: cnchar's name, label: the\n"
    "  paper's five classes or null, confidence: its probability): the one the build\n"
    "  trained unless --classifier FILE; --no-labels leaves them null.\n";

double rounded(double value) { return std::round(value * 100) / 100; }

json roundedList(const std::vector<double>& values) {
  json list = json::array();
  for (double v : values) list.push_back(rounded(v));
  return list;
}

json pointsJson(const std::vector<cv::Point2d>& points) {
  json list = json::array();
  for (const auto& p : points) list.push_back({rounded(p.x), rounded(p.y)});
  return list;
}

json workingPointJson(cv::Point p, const FrameTransform& transform) {
  const cv::Point2d q = transform.toInput(cv::Point2d(p.x, p.y));
  return {rounded(q.x), rounded(q.y)};
}

json stagesJson(const DecompositionResult& result) {
  const auto& t = result.transform;
  json contours = json::array();
  for (const auto& contour : result.contours) {
    json points = json::array();
    for (const auto& p : contour.points) points.push_back(workingPointJson(p, t));
    contours.push_back({{"hole", contour.is_hole}, {"points", points}});
  }
  json candidates = json::array();
  for (const auto& c : result.candidates) {
    candidates.push_back({{"point", workingPointJson(c.position, t)},
                          {"cross_corner", c.is_cross_corner},
                          {"tangent_ends",
                           {pointsJson({t.toInput(c.tangent_end_previous)}).front(),
                            pointsJson({t.toInput(c.tangent_end_following)}).front()}}});
  }
  json corners = json::array();
  for (const auto& at : result.cross_corners) {
    corners.push_back(workingPointJson(result.contours[at.contour].points[at.index], t));
  }
  json links = json::array();
  for (const auto& link : result.links) {
    links.push_back({{"from", link.from}, {"to", link.to}, {"rule", link.rule}});
  }
  return {{"binary", "binary.png"},
          {"working_frame",
           {{"size", result.binary_working.cols},
            {"scale", t.scale},
            {"offset", {t.offset.x, t.offset.y}}}},
          {"contours", contours},
          {"holes", result.hole_count},
          {"candidates", candidates},
          {"cross_corners", corners},
          {"links", links}};
}

void writePng(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) {
    throw std::runtime_error(path.string() + ": cannot be written");
  }
}

void writeJsonAtomically(const fs::path& path, const json& value) {
  const fs::path temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary);
    out << value.dump(1) << "\n";
    if (!out) throw std::runtime_error(temporary.string() + ": cannot be written");
  }
  fs::rename(temporary, path);
}

/// Writes the masks as PREFIXstroke_NNN.png and returns the strokes' JSON.
json strokesJson(const DecompositionResult& result, const std::string& prefix,
                 const fs::path& out_dir, const learn::StrokeClassifier* classifier) {
  const std::vector<learn::Prediction> predictions =
      classifier ? learn::classifyStrokes(result, *classifier) : std::vector<learn::Prediction>{};
  json strokes = json::array();
  for (size_t s = 0; s < result.strokes.size(); ++s) {
    const auto& stroke = result.strokes[s];
    char name[32];
    std::snprintf(name, sizeof name, "stroke_%03zu.png", s);
    writePng(out_dir / (prefix + name), stroke.mask_input);
    json contour = json::array();
    for (const auto& p : stroke.contour_working) {
      contour.push_back(workingPointJson(p, result.transform));
    }
    strokes.push_back({{"index", s},
                       {"mask", prefix + name},
                       {"contour", contour},
                       {"skeleton", pointsJson(stroke.skeleton_input)},
                       {"width", roundedList(stroke.width_input)},
                       {"points", pointsJson(stroke.points_input)},
                       {"representation", pointsJson(stroke.representation)},
                       {"label", nullptr},
                       {"type", nullptr},
                       {"confidence", nullptr}});
    if (s < predictions.size()) {
      const auto label = learn::paperClassOf(predictions[s].type);
      strokes.back()["label"] = label ? json(*label) : json();
      strokes.back()["type"] = predictions[s].type;
      strokes.back()["confidence"] = std::round(predictions[s].confidence * 1000) / 1000;
    }
  }
  return strokes;
}

}  // namespace

int runDecompose(int argc, char** argv) {
  std::string image_path, out_dir, method = "bridges", order_by = "model";
  fs::path order_model_path = order::defaultModelPath();
  std::string classifier_path = learn::defaultClassifierPath();
  bool classifier_given = false, labels = true;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else if ((arg == "--out" || arg == "--method" || arg == "--order") && i + 1 < argc) {
      (arg == "--out" ? out_dir : arg == "--method" ? method : order_by) = argv[++i];
    } else if (arg == "--order-model" && i + 1 < argc) {
      order_model_path = argv[++i];
    } else if (arg == "--classifier" && i + 1 < argc) {
      classifier_path = argv[++i];
      classifier_given = true;
    } else if (arg == "--no-labels") {
      labels = false;
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "shufa decompose: unknown or incomplete option '" << arg << "'\n";
      return 2;
    } else if (image_path.empty()) {
      image_path = arg;
    } else {
      std::cerr << "shufa decompose: more than one IMAGE given ('" << arg << "')\n";
      return 2;
    }
  }
  if (image_path.empty() || out_dir.empty()) {
    std::cerr << "shufa decompose: IMAGE and --out DIR are required (see --help)\n";
    return 2;
  }
  if (order_by != "model" && order_by != "reading") {
    std::cerr << "shufa decompose: --order must be model or reading, got '" << order_by << "'\n";
    return 2;
  }
  DecomposeParams params;
  try {
    params.method = parseMethod(method);
  } catch (const DecomposeError& error) {
    std::cerr << "shufa decompose: " << error.what() << "\n";
    return 2;
  }
  try {
    std::optional<order::StrokeOrderModel> order_model;
    if (order_by == "model") order_model = order::StrokeOrderModel::load(order_model_path);
    std::optional<learn::StrokeClassifier> classifier;
    if (labels && (classifier_given || fs::exists(classifier_path))) {
      classifier = learn::StrokeClassifier::load(classifier_path);
    } else if (labels) {
      std::cerr << "shufa decompose: no classifier at " << classifier_path
                << ": strokes are left unlabeled\n";
    }
    const cv::Mat image = loadImage(image_path, params);
    PageDecomposition page = decomposePage(image, params);
    for (auto& character : page.characters) {
      order::orderStrokes(character, order_model ? &*order_model : nullptr);
    }

    fs::create_directories(out_dir);
    json characters = json::array();
    for (size_t c = 0; c < page.characters.size(); ++c) {
      const DecompositionResult& character = page.characters[c];
      // The first character keeps the single-character names of the contract.
      const std::string prefix = c == 0 ? "" : "char_" + std::to_string(c) + "_";
      const cv::Rect box = page.boxes[c];
      characters.push_back({{"index", c},
                            {"box", {box.x, box.y, box.width, box.height}},
                            {"strokes", strokesJson(character, prefix, out_dir,
                                                    classifier ? &*classifier : nullptr)}});
    }
    const DecompositionResult& result = page.characters.front();
    writePng(fs::path(out_dir) / "binary.png", page.page.ink);
    writePng(fs::path(out_dir) / "overlay.png", renderOverlay(image, page.characters));
    const json document = {
        {"input", {{"width", result.input_size.width}, {"height", result.input_size.height}}},
        {"method", method},
        {"order", order_by},
        {"overlay", "overlay.png"},
        {"strokes", characters.front().at("strokes")},
        {"characters", characters},
        {"page",
         {{"stroke_width", rounded(page.page.stroke_width_px)},
          {"grid_lines_removed", page.page.grid_lines}}},
        {"stages", stagesJson(result)}};
    writeJsonAtomically(fs::path(out_dir) / "result.json", document);
    std::cout << "shufa decompose: " << page.characters.size() << " character(s), "
              << result.strokes.size() << " strokes in the first; wrote "
              << (fs::path(out_dir) / "result.json").string() << " and "
              << (fs::path(out_dir) / "overlay.png").string() << "\n";
    return 0;
  } catch (const DecomposeError& error) {
    std::cerr << "shufa decompose: " << error.what() << "\n";
  } catch (const std::exception& error) {
    std::cerr << "shufa decompose: " << error.what() << "\n";
  }
  return 1;
}

}  // namespace shufa::cli
