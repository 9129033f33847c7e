// shufa decompose IMAGE --out DIR: writes result.json, stroke masks, stage images and
// overlay.png (the contract other tools depend on; see docs/cli.md).
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "codec/codec.hpp"
#include "commands.hpp"
#include "decompose/decompose.hpp"
#include "decompose/params.hpp"
#include "order/order.hpp"
#include "pipeline/read_page.hpp"
#include "pipeline/result_json.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace shufa::decompose;

constexpr const char* kUsage =
    "usage: shufa decompose IMAGE --out DIR [--method bridges|paper] [--order model|reading]\n"
    "                       [--order-model FILE] [--classifier FILE] [--no-labels]\n"
    "                       [--param NAME=VALUE]...\n"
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
    "  trained unless --classifier FILE; --no-labels leaves them null.\n"
    "  --param NAME=VALUE sets a decomposition parameter (repeatable; result.json's\n"
    "  \"params\" records those that differ from the defaults). The parameters:\n";

/// The parameters --param takes, with their defaults, wrapped to the usage's width.
std::string parameterList() {
  std::string text = " ", line;
  const json defaults = paramsJson(DecomposeParams{});
  for (const auto& [name, value] : defaults.items()) {
    const std::string entry = " " + name + "=" + value.dump();
    if (line.size() + entry.size() > 86) {
      text += line + "\n ";
      line.clear();
    }
    line += entry;
  }
  return text + line + "\n";
}

std::string fileName(const std::string& name) { return name; }

void writeJsonAtomically(const fs::path& path, const json& value) {
  const fs::path temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary);
    out << value.dump(1) << "\n";
    if (!out) throw std::runtime_error(temporary.string() + ": cannot be written");
  }
  fs::rename(temporary, path);
}

}  // namespace

int runDecompose(int argc, char** argv) {
  std::string image_path, out_dir, method = "bridges", order_by = "model";
  fs::path order_model_path = order::defaultModelPath();
  std::string classifier_path = learn::defaultClassifierPath();
  bool classifier_given = false, labels = true;
  std::vector<std::string> assignments;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage << parameterList();
      return 0;
    } else if (arg == "--param" && i + 1 < argc) {
      assignments.push_back(argv[++i]);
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
    for (const auto& assignment : assignments) setParamAssignment(params, assignment);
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
    const pipeline::PageReading reading = pipeline::readPage(
        image, params,
        {order_model ? &*order_model : nullptr, classifier ? &*classifier : nullptr});
    const PageDecomposition& page = reading.page;
    const auto& predictions = reading.predictions;

    fs::create_directories(out_dir);
    for (size_t c = 0; c < page.characters.size(); ++c) {
      const DecompositionResult& character = page.characters[c];
      for (size_t s = 0; s < character.strokes.size(); ++s) {
        codec::writePng(fs::path(out_dir) / pipeline::maskFileName(pipeline::characterPrefix(c), s),
                        character.strokes[s].mask_input);
      }
    }
    const DecompositionResult& result = page.characters.front();
    codec::writePng(fs::path(out_dir) / "binary.png", page.page.ink);
    codec::writePng(fs::path(out_dir) / "overlay.png", renderOverlay(image, page.characters));
    json document = pipeline::pageJson(page, predictions, fileName);
    document["method"] = method;
    document["order"] = order_by;
    document["params"] = changedParamsJson(params);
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
