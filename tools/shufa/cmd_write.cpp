// shufa write IMAGE: decompose, classify, plan, preflight, then stream to a controller or
// write a G-code file.
#include <pthread.h>
#include <unistd.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <numbers>
#include <optional>
#include <string>
#include <thread>

#include "args.hpp"
#include "commands.hpp"
#include "control/input.hpp"
#include "control/plan.hpp"
#include "control/recovery.hpp"
#include "decompose/decompose.hpp"
#include "dispatch/dispatch.hpp"
#include "learn/classify.hpp"
#include "machine/machine.hpp"
#include "order/order.hpp"
#include "pipeline.hpp"
#include "stop_signals.hpp"
#include "style/style.hpp"

namespace shufa::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage =
    "usage: shufa write IMAGE [--style NAME] [--styles-dir DIR] [--arm FILE]\n"
    "                         [--dispatch URL | --gcode FILE] [--classifier FILE]\n"
    "                         [--cell-mm MM] [--at U,V] [--column] [--gamma G] [--phi P]\n"
    "                         [--width input|style] [--anchors K] [--rx-buffer BYTES]\n"
    "                         [--timeout S] [--from-stroke K]\n"
    "  Decomposes every character of IMAGE, names its strokes, maps them onto the style's\n"
    "  strokes (default kai-mean), lays them out on the board (cells of --cell-mm, default\n"
    "  80, from board point --at U,V mm, default 0,0; a row, or a --column), solves the\n"
    "  arm's joints (default the shipped paper-4dof arm) and checks the whole job. Each style\n"
    "  stroke is pinned to the detected skeleton at --anchors K points (default 4; 1: the\n"
    "  paper's Eq. 6-7, start and end only). Then:\n"
    "    --dispatch URL  streams it (tcp://HOST:PORT or serial:///dev/ttyUSB0?baud=115200)\n"
    "                    with GRBL character counting; Ctrl-C stops the arm (soft reset);\n"
    "                    --from-stroke K resumes at stroke K (1-based): lift, travel above\n"
    "                    its start, descend, then the job from there\n"
    "    --gcode FILE    writes it as G-code for another sender\n"
    "  and without either prints the plan. Exit 0 only when every line was acknowledged,\n"
    "  or the file written; 1 when the job fails preflight or streaming; 2 for bad usage.\n";

struct WriteOptions {
  std::string image, style = "kai-mean", styles_dir, arm = control::defaultArmPath();
  std::string dispatch_url, gcode_path, classifier = learn::defaultClassifierPath();
  control::PlanParams plan;
  int rx_buffer_bytes = 0;
  double timeout_s = 5;
  int from_stroke = 0;  // 1-based; 0: the whole job
};

cv::Point2d parsePoint(const std::string& option, const std::string& text) {
  const size_t comma = text.find(',');
  if (comma == std::string::npos) {
    throw std::invalid_argument(option + " needs U,V in millimetres, got '" + text + "'");
  }
  size_t used_u = 0, used_v = 0;
  double u = 0, v = 0;
  try {
    u = std::stod(text.substr(0, comma), &used_u);
    v = std::stod(text.substr(comma + 1), &used_v);
  } catch (const std::exception&) {
    used_u = 0;
  }
  if (used_u != comma || used_v != text.size() - comma - 1 || !std::isfinite(u) ||
      !std::isfinite(v)) {
    throw std::invalid_argument(option + " needs U,V in millimetres, got '" + text + "'");
  }
  return {u, v};
}

/// Parses the command line; std::invalid_argument for anything wrong.
WriteOptions parseOptions(int argc, char** argv) {
  WriteOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    const auto value = [&]() -> std::string {
      if (!has_value) throw std::invalid_argument(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--style") {
      options.style = value();
    } else if (arg == "--styles-dir") {
      options.styles_dir = value();
    } else if (arg == "--arm") {
      options.arm = value();
    } else if (arg == "--dispatch") {
      options.dispatch_url = value();
    } else if (arg == "--gcode") {
      options.gcode_path = value();
    } else if (arg == "--classifier") {
      options.classifier = value();
    } else if (arg == "--cell-mm") {
      options.plan.layout.cell_mm = requirePositiveNumber(arg, value());
      if (options.plan.layout.cell_mm < 5) throw std::invalid_argument("--cell-mm at least 5");
    } else if (arg == "--at") {
      options.plan.layout.first_cell_mm = parsePoint(arg, value());
    } else if (arg == "--column") {
      options.plan.layout.column = true;
    } else if (arg == "--gamma") {
      options.plan.gamma = requirePositiveNumber(arg, value());
    } else if (arg == "--phi") {
      options.plan.phi = requirePositiveNumber(arg, value());
    } else if (arg == "--anchors") {
      options.plan.style_anchors = requirePositiveInt(arg, value());
      if (options.plan.style_anchors > 64) throw std::invalid_argument("--anchors at most 64");
    } else if (arg == "--width") {
      const std::string from = value();
      if (from != "input" && from != "style") {
        throw std::invalid_argument("--width must be input or style, got '" + from + "'");
      }
      options.plan.width_from_input = from == "input";
    } else if (arg == "--rx-buffer") {
      options.rx_buffer_bytes = requirePositiveInt(arg, value());
    } else if (arg == "--timeout") {
      options.timeout_s = requirePositiveNumber(arg, value());
    } else if (arg == "--from-stroke") {
      options.from_stroke = requirePositiveInt(arg, value());
    } else if (!arg.empty() && arg[0] == '-') {
      throw std::invalid_argument("unknown option '" + arg + "'");
    } else if (options.image.empty()) {
      options.image = arg;
    } else {
      throw std::invalid_argument("more than one IMAGE given ('" + arg + "')");
    }
  }
  if (options.image.empty()) throw std::invalid_argument("IMAGE is required (see --help)");
  if (!options.dispatch_url.empty() && !options.gcode_path.empty()) {
    throw std::invalid_argument("--dispatch and --gcode exclude each other");
  }
  if (options.rx_buffer_bytes == 1) throw std::invalid_argument("--rx-buffer must be >= 2");
  if (options.from_stroke > 0 && options.dispatch_url.empty())
    throw std::invalid_argument("--from-stroke needs --dispatch URL");
  return options;
}

void printPlan(const control::JobPlan& plan, size_t characters, size_t lines) {
  std::printf(
      "shufa write: %zu character(s), %zu strokes, %zu moves, %zu G-code lines, %.1f s of "
      "writing planned; preflight passed\n",
      characters, plan.strokes.size(), plan.program.waypoints.size(), lines,
      plan.program.duration_s);
}

/// "1:05": seconds as minutes and seconds.
std::string clock(double seconds) {
  const long whole = std::lround(std::max(0.0, seconds));
  char text[32];
  std::snprintf(text, sizeof text, "%ld:%02ld", whole / 60, whole % 60);
  return text;
}

/// A progress bar on stderr when it is a terminal: lines acknowledged, elapsed and remaining
/// time (the plan's, from the last acknowledged line).
dispatch::ProgressCallback progressBar(const std::vector<double>& line_times) {
  if (!isatty(STDERR_FILENO) || line_times.empty()) return {};
  const auto start = std::chrono::steady_clock::now();
  return [line_times, start](const dispatch::Progress& progress) {
    const double share =
        progress.lines_total > 0 ? double(progress.lines_acked) / progress.lines_total : 0;
    const int filled = static_cast<int>(share * 30);
    const size_t acked = std::min<size_t>(progress.lines_acked, line_times.size());
    const double done_s = acked > 0 ? line_times[acked - 1] : 0;
    const double elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "\r[%-30s] %3.0f%% %ld/%ld lines, %s elapsed, %s left %s   ",
                 std::string(filled, '#').c_str(), share * 100, progress.lines_acked,
                 progress.lines_total, clock(elapsed_s).c_str(),
                 clock(line_times.back() - done_s).c_str(),
                 std::string(dispatch::toString(progress.state)).c_str());
    std::fflush(stderr);
  };
}

/// What to run before the job, for the one line that says why nothing was sent.
std::string remedyHint(machine::Remedy remedy, const control::Arm& arm, const std::string& url) {
  switch (remedy) {
    case machine::Remedy::Park:
      return "; to lift the pen and park: shufa arm park " + url +
             " (or resume with --from-stroke K)";
    case machine::Remedy::SetPose:
      return "; if the arm is not there, declare where it is: shufa arm set-pose " + url +
             " --home (or --joints J1,J2,...)" +
             (arm.homing_switches ? ", or home it: shufa arm home " + url : std::string());
    case machine::Remedy::Unlock:
      return "; home it (shufa arm home " + url + ") or unlock it (shufa arm unlock " + url + ")";
    case machine::Remedy::Wait:
      return "; wait until it is Idle (shufa arm status " + url + ")";
    case machine::Remedy::None:
      break;
  }
  return {};
}

void warnAboutLimits(const machine::JobStart& start, const std::string& url) {
  if (!start.limits_problem.empty())
    std::fprintf(stderr, "shufa write: warning: cannot read the controller's limits: %s\n",
                 start.limits_problem.c_str());
  if (start.slowed())
    std::fprintf(stderr,
                 "shufa write: warning: the controller's own rates and accelerations ($110-$113, "
                 "$120-$123) will slow this job from %.1f s to about %.1f s: run shufa arm "
                 "configure %s to set them from the arm file\n",
                 start.planned_s, start.controller_s, url.c_str());
}

/// Streams the job from where the arm is (its first move checked, or its re-entry at
/// --from-stroke); a stop signal stops the arm (soft reset).
int streamJob(const WriteOptions& options, const control::Arm& arm,
              const control::JointProgram& job, StopSignals& stop_signals) {
  dispatch::StreamerParams params;
  params.rx_buffer_bytes = options.rx_buffer_bytes;
  params.timeout_s = options.timeout_s;
  machine::Machine machine(dispatch::openTransport(options.dispatch_url, options.timeout_s), arm,
                           options.plan, params);
  // From here a signal cancels the job (latched until streaming starts).
  AttachedStreamer attached(stop_signals, machine.streamer());
  const dispatch::ControllerInfo info = machine.connect();
  const machine::JobStart start = machine::prepareJob(machine, job, options.from_stroke - 1);
  const std::string& url = options.dispatch_url;
  if (!start.problem.empty()) {
    std::fprintf(stderr, "shufa write: nothing sent: %s%s\n", start.problem.c_str(),
                 remedyHint(start.remedy, arm, url).c_str());
    return 1;
  }
  if (options.from_stroke > 0)
    std::fprintf(stderr, "shufa write: resuming at stroke %d of %d: lift, travel, descend\n",
                 options.from_stroke, control::strokeCount(job));
  warnAboutLimits(start, url);
  std::fprintf(stderr,
               "shufa write: streaming %zu lines to %s (receive buffer %d bytes), %.1f s planned\n",
               start.lines.size(), url.c_str(), info.rx_buffer_bytes, start.planned_s);
  const dispatch::StreamResult result =
      machine.stream(start.lines, progressBar(dispatch::plannedLineTimes(start.lines)));
  if (isatty(STDERR_FILENO)) std::fputc('\n', stderr);
  if (result.outcome == dispatch::Outcome::Done) {
    std::printf("shufa write: done, %ld lines acknowledged in %.1f s\n", result.last_acked_line + 1,
                result.elapsed_s);
    return 0;
  }
  std::string position;
  for (double value : result.position)
    position += (position.empty() ? "" : ", ") + std::to_string(value);
  std::fprintf(stderr, "shufa write: %s: %s; last acknowledged line %ld of %zu, position [%s]%s\n",
               std::string(dispatch::toString(result.outcome)).c_str(), result.error.c_str(),
               result.last_acked_line + 1, start.lines.size(), position.c_str(),
               remedyHint(machine::Remedy::Park, arm, url).c_str());
  return 1;
}

}  // namespace

int runWrite(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::cout << kUsage;
      return 0;
    }
  }
  WriteOptions options;
  try {
    options = parseOptions(argc, argv);
    if (!options.dispatch_url.empty()) dispatch::parseTransportUrl(options.dispatch_url);
  } catch (const std::exception& error) {
    std::cerr << "shufa write: " << error.what() << "\n";
    return 2;
  }
  StopSignals stop_signals;
  try {
    const control::Arm arm = control::readArm(options.arm);
    const style::Style style = style::readStyle(
        style::findStyleFile(options.style, style::userStylesDir(options.styles_dir)));
    const auto characters = charactersFromImage(options.image, options.classifier);
    const control::JobPlan plan = control::planJob(characters, style, arm, options.plan);
    if (!plan.preflight.ok) {
      std::cerr << "shufa write: preflight failed: " << plan.preflight.message << "\n";
      return 1;
    }
    const std::vector<std::string> lines = control::toGcode(arm, plan.program);
    printPlan(plan, characters.size(), lines.size());
    if (!options.gcode_path.empty()) {
      dispatch::writeGcodeFile(lines, options.gcode_path);
      std::printf("shufa write: wrote %s\n", options.gcode_path.c_str());
      return 0;
    }
    if (!options.dispatch_url.empty()) return streamJob(options, arm, plan.program, stop_signals);
    return 0;
  } catch (const std::exception& error) {
    std::cerr << "shufa write: " << error.what() << "\n";
  }
  return 1;
}

}  // namespace shufa::cli
