// shufa render (IMAGE | JOB): the preview of the robot writing, as frames and the flat ink.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "args.hpp"
#include "codec/codec.hpp"
#include "commands.hpp"
#include "dispatch/dispatch.hpp"
#include "learn/classify.hpp"
#include "pipeline.hpp"
#include "render/render.hpp"
#include "style/style.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage =
    "usage: shufa render (IMAGE | JOB.gcode) --out DIR [--fps N] [--size WxH]\n"
    "                    [--camera AZ,EL,DIST] [--style NAME] [--styles-dir DIR] [--arm FILE]\n"
    "                    [--classifier FILE] [--cell-mm MM] [--anchors K]\n"
    "  Writes DIR/frame_NNNN.png, the arm writing seen by an orbiting camera (off-screen\n"
    "  OpenGL ES through EGL), --fps frames per second of the job (default 10; 0: none; the\n"
    "  last frame is the end), and\n"
    "  DIR/ink.png, what the robot wrote: for an IMAGE, planned as `shufa write` plans it\n"
    "  and drawn in the image's own frame and size, to lay over it; for a G-code JOB (.gcode,\n"
    "  .nc, .ngc: as `shufa write --gcode` writes them, on the default board), the board\n"
    "  around the ink at 4 px/mm.\n"
    "  --size WxH          frame size (default 640x480)\n"
    "  --camera AZ,EL,DIST azimuth and elevation in degrees, distance in mm\n"
    "  Exit 1 when the job cannot be planned or rendered (no EGL: ink.png is still written).\n";

struct RenderOptions {
  std::string input, out, style = "kai-mean", styles_dir, arm = control::defaultArmPath();
  std::string classifier = learn::defaultClassifierPath();
  double fps = 10;
  render::RenderParams frame;
  render::Camera camera;
  control::PlanParams plan;
};

std::vector<double> numbers(const std::string& option, const std::string& text, char separator,
                            size_t count) {
  std::vector<double> values;
  size_t start = 0;
  for (size_t i = 0; i < count; ++i) {
    const size_t end = i + 1 < count ? text.find(separator, start) : text.size();
    if (end == std::string::npos) break;
    const std::string part = text.substr(start, end - start);
    char* stop = nullptr;
    const double value = std::strtod(part.c_str(), &stop);
    if (part.empty() || *stop != '\0' || !std::isfinite(value)) break;
    values.push_back(value);
    start = end + 1;
  }
  if (values.size() != count) {
    throw std::invalid_argument(option + ": cannot read '" + text + "'");
  }
  return values;
}

RenderOptions parseOptions(int argc, char** argv) {
  RenderOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--out") {
      options.out = value();
    } else if (arg == "--fps") {
      const std::string text = value();
      options.fps = text == "0" ? 0 : requirePositiveNumber(arg, text);
      if (options.fps > 120) throw std::invalid_argument("--fps at most 120");
    } else if (arg == "--size") {
      const auto size = numbers(arg, value(), 'x', 2);
      if (size[0] < 16 || size[1] < 16 || size[0] > 4096 || size[1] > 4096 ||
          size[0] != std::floor(size[0]) || size[1] != std::floor(size[1]))
        throw std::invalid_argument("--size is WxH, 16 to 4096 pixels each");
      options.frame.width = static_cast<int>(size[0]);
      options.frame.height = static_cast<int>(size[1]);
    } else if (arg == "--camera") {
      const auto camera = numbers(arg, value(), ',', 3);
      if (!(camera[2] > 0)) throw std::invalid_argument("--camera distance must be positive");
      options.camera.azimuth_deg = camera[0];
      options.camera.elevation_deg = camera[1];
      options.camera.distance_mm = camera[2];
    } else if (arg == "--style") {
      options.style = value();
    } else if (arg == "--styles-dir") {
      options.styles_dir = value();
    } else if (arg == "--arm") {
      options.arm = value();
    } else if (arg == "--classifier") {
      options.classifier = value();
    } else if (arg == "--cell-mm") {
      options.plan.layout.cell_mm = requirePositiveNumber(arg, value());
      if (options.plan.layout.cell_mm < 5) throw std::invalid_argument("--cell-mm at least 5");
    } else if (arg == "--anchors") {
      options.plan.style_anchors = requirePositiveInt(arg, value());
      if (options.plan.style_anchors > 64) throw std::invalid_argument("--anchors at most 64");
    } else if (!arg.empty() && arg[0] == '-') {
      throw std::invalid_argument("unknown option '" + arg + "'");
    } else if (options.input.empty()) {
      options.input = arg;
    } else {
      throw std::invalid_argument("more than one input given ('" + arg + "')");
    }
  }
  if (options.input.empty()) throw std::invalid_argument("IMAGE or JOB is required (see --help)");
  if (options.out.empty()) throw std::invalid_argument("--out DIR is required");
  return options;
}

bool isJobFile(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  return ext == ".gcode" || ext == ".nc" || ext == ".ngc";
}

std::vector<std::string> readLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

/// The board around the ink, 5 mm beyond it on every side, at 4 px/mm.
cv::Mat boardView(const std::vector<render::InkStroke>& ink) {
  constexpr double kPxPerMm = 4, kMarginMm = 5;
  cv::Rect2d box;
  bool first = true;
  for (const auto& stroke : ink) {
    for (size_t i = 0; i < stroke.points_mm.size(); ++i) {
      const double r = stroke.width_mm[i] / 2;
      const cv::Rect2d around(stroke.points_mm[i].x - r, stroke.points_mm[i].y - r, 2 * r, 2 * r);
      box = first ? around : (box | around);
      first = false;
    }
  }
  if (first) box = {0, 0, 10, 10};
  box.x -= kMarginMm;
  box.y -= kMarginMm;
  box.width += 2 * kMarginMm;
  box.height += 2 * kMarginMm;
  cv::Mat image(static_cast<int>(std::ceil(box.height * kPxPerMm)),
                static_cast<int>(std::ceil(box.width * kPxPerMm)), CV_8U, cv::Scalar(255));
  render::BoardToImage map;
  map.px_per_mm = kPxPerMm;
  map.offset_px = -box.tl() * kPxPerMm;
  render::drawInk(image, ink, map);
  return image;
}

}  // namespace

int runRender(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::cout << kUsage;
      return 0;
    }
  }
  RenderOptions options;
  try {
    options = parseOptions(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "shufa render: " << error.what() << "\n";
    return 2;
  }
  try {
    const control::Arm arm = control::readArm(options.arm);
    control::JointProgram program;
    cv::Mat ink_image;
    fs::create_directories(options.out);
    if (isJobFile(options.input)) {
      program = render::programFromGcode(readLines(options.input), arm, options.plan.board);
      ink_image = boardView(render::inkUpTo(arm, program, program.duration_s));
    } else {
      const style::Style style = style::readStyle(
          style::findStyleFile(options.style, style::userStylesDir(options.styles_dir)));
      cv::Size input_size;
      const auto characters = charactersFromImage(options.input, options.classifier, &input_size);
      const control::JobPlan plan = control::planJob(characters, style, arm, options.plan);
      if (!plan.preflight.ok) {
        std::cerr << "shufa render: preflight failed: " << plan.preflight.message << "\n";
        return 1;
      }
      program = plan.program;
      std::vector<cv::Rect2d> boxes;
      for (const auto& c : characters) boxes.push_back(c.box_px);
      ink_image = render::paperView(render::inkUpTo(arm, program, program.duration_s), boxes,
                                    options.plan.layout, input_size);
    }
    codec::writePng(fs::path(options.out) / "ink.png", ink_image);
    if (options.fps == 0) {
      std::printf("shufa render: wrote %s/ink.png\n", options.out.c_str());
      return 0;
    }
    render::Renderer renderer(options.frame);
    render::Scene scene;
    scene.arm = &arm;
    scene.board = program.board;
    // Every 1/fps s from the start, and the last at the end: the written character.
    constexpr double kMaxFrames = 100000;
    const double wanted = std::ceil(program.duration_s * options.fps - 1e-9) + 1;
    if (!(wanted <= kMaxFrames)) {
      std::cerr << "shufa render: " << wanted
                << " frames are too many (at most 100000): lower --fps\n";
      return 1;
    }
    const int frames = static_cast<int>(wanted);
    for (int k = 0; k < frames; ++k) {
      const double t = std::min(program.duration_s, k / options.fps);
      scene.q_rad = render::jointsAt(program, t);
      scene.ink = render::inkUpTo(arm, program, t);
      char name[32];
      std::snprintf(name, sizeof name, "frame_%04d.png", k);
      codec::writePng(fs::path(options.out) / name, renderer.render(scene, options.camera));
    }
    std::printf("shufa render: wrote %d frames (%.3f s of writing at %g fps) and ink.png to %s\n",
                frames, program.duration_s, options.fps, options.out.c_str());
    return 0;
  } catch (const std::exception& error) {
    std::cerr << "shufa render: " << error.what() << "\n";
  }
  return 1;
}

}  // namespace shufa::cli
