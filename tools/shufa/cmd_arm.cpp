// shufa arm COMMAND URL: machine control of a GRBL arm (status, set-pose, home, unlock, jog,
// configure, park). Exit 0 on success, 1 on failure (one line on stderr), 2 on bad usage.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "control/kinematics.hpp"
#include "machine/machine.hpp"
#include "stop_signals.hpp"

namespace shufa::cli {
namespace {

constexpr const char* kUsage =
    "usage: shufa arm COMMAND URL [--arm FILE] [--timeout S]\n"
    "  status                       state, joints (work coordinates), tip on the board, pen\n"
    "  set-pose (--home | --joints J1,J2,...)  declare where the arm is (G10 L20), no motion\n"
    "  home                         $H (the arm file must have homing switches)\n"
    "  unlock                       $X\n"
    "  jog (--joint N --by DEG | --board DU,DV,DH)  a joint, or the tip in board mm (DH: off\n"
    "                               the board), checked against the arm before it is sent\n"
    "  configure                    write the arm file's max rates and accelerations\n"
    "                               ($110-$113, $120-$123) and read them back\n"
    "  park                         lift the pen along the board's normal, then go home\n"
    "  URL is tcp://HOST:PORT or serial:///dev/ttyUSB0?baud=115200; the arm defaults to the\n"
    "  shipped one. Exit 0 on success, 1 on failure, 2 for bad usage.\n";

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct ArmOptions {
  std::string command, url, arm_path = control::defaultArmPath();
  double timeout_s = 5;
  bool home = false;
  std::vector<double> joints;    // set-pose --joints
  int joint = 0;                 // jog --joint, 1-based
  std::optional<double> by_deg;  // jog --by
  std::vector<double> board_mm;  // jog --board
};

std::vector<double> parseNumbers(const std::string& option, const std::string& text,
                                 size_t count_min, size_t count_max) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string piece;
  while (std::getline(stream, piece, ',')) {
    size_t used = 0;
    double value = 0;
    try {
      value = std::stod(piece, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (piece.empty() || used != piece.size() || !std::isfinite(value))
      throw UsageError(option + " needs numbers separated by commas, got '" + text + "'");
    values.push_back(value);
  }
  if (values.size() < count_min || values.size() > count_max)
    throw UsageError(option + " needs " + std::to_string(count_min) +
                     (count_max > count_min ? " to " + std::to_string(count_max) : "") +
                     " values, got '" + text + "'");
  return values;
}

ArmOptions parseOptions(int argc, char** argv) {
  ArmOptions options;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw UsageError(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--arm") {
      options.arm_path = value();
    } else if (arg == "--timeout") {
      options.timeout_s = requirePositiveNumber(arg, value());
    } else if (arg == "--home") {
      options.home = true;
    } else if (arg == "--joints") {
      options.joints = parseNumbers(arg, value(), 1, 6);
    } else if (arg == "--joint") {
      options.joint = requirePositiveInt(arg, value());
    } else if (arg == "--by") {
      options.by_deg = parseNumbers(arg, value(), 1, 1)[0];
    } else if (arg == "--board") {
      options.board_mm = parseNumbers(arg, value(), 3, 3);
    } else if (!arg.empty() && arg[0] == '-' && arg != "-") {
      throw UsageError("unknown option '" + arg + "'");
    } else {
      positional.push_back(arg);
    }
  }
  if (positional.size() != 2) throw UsageError("COMMAND and URL are required (see --help)");
  options.command = positional[0];
  options.url = positional[1];
  const std::string& c = options.command;
  if (c != "status" && c != "set-pose" && c != "home" && c != "unlock" && c != "jog" &&
      c != "configure" && c != "park")
    throw UsageError("unknown command '" + c + "' (see --help)");
  if (c == "set-pose" && options.home == !options.joints.empty())
    throw UsageError("set-pose needs --home or --joints J1,J2,... (one of them)");
  if (c == "jog") {
    const bool by_joint = options.joint > 0 || options.by_deg;
    if (by_joint == !options.board_mm.empty())
      throw UsageError("jog needs --joint N --by DEG or --board DU,DV,DH (one of them)");
    if (by_joint && (options.joint == 0 || !options.by_deg))
      throw UsageError("a joint jog needs both --joint N and --by DEG");
  }
  return options;
}

std::string fixed(double value, int decimals = 3) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

void printStatus(const machine::MachineStatus& status) {
  std::printf("state: %s\n", std::string(dispatch::toString(status.state)).c_str());
  if (status.joints_deg.empty()) {
    std::printf("joints: unknown (%s)\n", status.range_problem.c_str());
    return;
  }
  std::printf("joints (deg, work coordinates): %s  [from %s]\n",
              machine::describeJoints(status.joints_deg).c_str(), status.pose_source.c_str());
  if (!status.machine_deg.empty())
    std::printf("machine position (deg): %s; work offset: %s\n",
                machine::describeJoints(status.machine_deg).c_str(),
                status.work_offset_deg.empty()
                    ? "unknown"
                    : machine::describeJoints(status.work_offset_deg).c_str());
  std::printf("tip (board mm): u %s, v %s, %s mm off the board; pen %s\n",
              fixed(status.tip.board_mm.x, 1).c_str(), fixed(status.tip.board_mm.y, 1).c_str(),
              fixed(status.tip.height_mm, 1).c_str(), status.pen_down ? "down" : "up");
  if (!status.range_problem.empty()) std::printf("warning: %s\n", status.range_problem.c_str());
}

void printSetting(const machine::SettingChange& change) {
  const char* what = change.key < 120 ? "max rate, deg/min" : "acceleration, deg/s^2";
  std::printf("$%d (%s): %s -> %s\n", change.key, what,
              change.old_value ? fixed(*change.old_value).c_str() : "unset",
              fixed(change.new_value).c_str());
}

int park(machine::Machine& arm, StopSignals& stop_signals) {
  AttachedStreamer attached(stop_signals, arm.streamer());
  std::string note;
  const dispatch::StreamResult result = arm.park({}, &note);
  if (!note.empty()) std::fprintf(stderr, "shufa arm park: %s\n", note.c_str());
  if (result.outcome != dispatch::Outcome::Done) {
    std::fprintf(stderr, "shufa arm park: %s: %s\n",
                 std::string(dispatch::toString(result.outcome)).c_str(), result.error.c_str());
    return 1;
  }
  std::printf("shufa arm park: parked at home (%s) in %.1f s\n",
              machine::describeJoints(result.position).c_str(), result.elapsed_s);
  return 0;
}

int run(const ArmOptions& options, StopSignals& stop_signals) {
  const control::Arm arm = control::readArm(options.arm_path);
  dispatch::StreamerParams params;
  params.timeout_s = options.timeout_s;
  machine::Machine machine(dispatch::openTransport(options.url, options.timeout_s), arm, {},
                           params);
  machine.connect();
  const std::string& c = options.command;
  if (c == "status") {
    printStatus(machine.status());
  } else if (c == "set-pose") {
    const std::vector<double> pose =
        options.home ? machine::toDegrees(arm.home_rad) : options.joints;
    machine.setPose(pose);
    std::printf("shufa arm set-pose: the arm is declared at %s\n",
                machine::describeJoints(pose).c_str());
    printStatus(machine.status());
  } else if (c == "home") {
    machine.home();
    std::printf("shufa arm home: homed\n");
    printStatus(machine.status());
  } else if (c == "unlock") {
    std::fprintf(stderr, "shufa arm unlock: warning: %s\n", machine.unlock().c_str());
    printStatus(machine.status());
  } else if (c == "jog") {
    const std::vector<double> target =
        options.board_mm.empty()
            ? machine.jointJogTarget(options.joint - 1, *options.by_deg)
            : machine.boardJogTarget(options.board_mm[0], options.board_mm[1], options.board_mm[2]);
    machine.jogTo(target);
    printStatus(machine.status());
  } else if (c == "configure") {
    for (const auto& change : machine.configure()) printSetting(change);
    std::printf("shufa arm configure: %s now holds arm %s's rates and accelerations (read back)\n",
                options.url.c_str(), arm.name.c_str());
  } else if (c == "park") {
    return park(machine, stop_signals);
  }
  return 0;
}

}  // namespace

int runArm(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::cout << kUsage;
      return 0;
    }
  }
  ArmOptions options;
  try {
    options = parseOptions(argc, argv);
    dispatch::parseTransportUrl(options.url);
  } catch (const std::exception& error) {
    std::cerr << "shufa arm: " << error.what() << "\n";
    return 2;
  }
  StopSignals stop_signals;
  try {
    return run(options, stop_signals);
  } catch (const std::exception& error) {
    std::cerr << "shufa arm " << options.command << ": " << error.what() << "\n";
  }
  return 1;
}

}  // namespace shufa::cli
