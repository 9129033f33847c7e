// shufa-armsim --listen HOST:PORT [--arm FILE] [--time-scale X] [--rx-buffer BYTES]
//              [--planner-blocks N] [--log FILE] [--flavor grbl|grblhal]
//              [--power-on zero|home] [--homing] [--settings defaults|arm]
// Serves the simulated controller until SIGTERM or SIGINT. Bad flags: exit 2, one line on
// stderr; a port it cannot bind: exit 1.
#include <signal.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "simulator.hpp"

namespace {

constexpr char kUsage[] =
    "usage: shufa-armsim [--listen HOST:PORT] [--arm FILE] [--time-scale X] [--rx-buffer BYTES]\n"
    "                    [--planner-blocks N] [--log FILE] [--flavor grbl|grblhal]\n"
    "                    [--power-on zero|home] [--homing] [--settings defaults|arm]\n"
    "A GRBL 1.1 controller simulator for an arm of 4 to 6 joints over TCP (docs/armsim.md).\n"
    "  --listen HOST:PORT    address to serve (default 127.0.0.1:2323; port 0: any free port)\n"
    "  --arm FILE            arm file: soft limits and max rates (default: the shipped arm)\n"
    "  --time-scale X        wall seconds per simulated second (default 1; 0: instantly)\n"
    "  --rx-buffer BYTES     receive buffer (default 1024, grbl flavor 128)\n"
    "  --planner-blocks N    planner queue (default 100, grbl flavor 15)\n"
    "  --log FILE            joint log: CSV line,x_deg,...,duration_s (one column per axis)\n"
    "  --flavor grbl|grblhal banner, $I and axes of grbl 1.1h (3 axes) or grblHAL (the arm's\n"
    "                        4 to 6; default)\n"
    "  --power-on zero|home  zero (default): position 0 at power-up, as a real controller, the\n"
    "                        arm resting at its home pose; home: starts at the home pose\n"
    "  --homing              homing switches: powers up in Alarm until $H (or $X)\n"
    "  --settings defaults|arm  max rates and accelerations: the firmware's defaults (500\n"
    "                        deg/min, 10 deg/s^2; the default) or the arm file's\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct CommandLine {
  shufa::armsim::SimulatorOptions options;
  std::string arm_path;
  std::optional<int> rx_buffer_bytes, planner_blocks;
  bool help = false;
};

int parseInt(const std::string& flag, const std::string& text) {
  int value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size())
    throw UsageError(flag + " wants an integer, not '" + text + "'");
  return value;
}

double parseNumber(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(value) || value < 0)
    throw UsageError(flag + " wants a number >= 0, not '" + text + "'");
  return value;
}

void parseListen(const std::string& text, shufa::armsim::SimulatorOptions& options) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
    throw UsageError("--listen wants HOST:PORT, not '" + text + "'");
  std::string host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  options.host = host;
  options.port = parseInt("--listen", text.substr(colon + 1));
  if (options.port < 0 || options.port > 65535)
    throw UsageError("--listen port must be 0-65535, not '" + text.substr(colon + 1) + "'");
}

void applyFlag(const std::string& flag, const std::string& value, CommandLine& line) {
  auto& options = line.options;
  if (flag == "--listen") {
    parseListen(value, options);
  } else if (flag == "--arm") {
    line.arm_path = value;
  } else if (flag == "--time-scale") {
    options.time_scale = parseNumber(flag, value);
  } else if (flag == "--rx-buffer") {
    line.rx_buffer_bytes = parseInt(flag, value);
  } else if (flag == "--planner-blocks") {
    line.planner_blocks = parseInt(flag, value);
  } else if (flag == "--log") {
    options.log_path = value;
  } else if (flag == "--flavor") {
    if (value != "grbl" && value != "grblhal")
      throw UsageError("--flavor wants grbl or grblhal, not '" + value + "'");
    options.flavor = value;
  } else if (flag == "--power-on") {
    if (value != "zero" && value != "home")
      throw UsageError("--power-on wants zero or home, not '" + value + "'");
    options.power_on = value;
  } else if (flag == "--settings") {
    if (value != "defaults" && value != "arm")
      throw UsageError("--settings wants defaults or arm, not '" + value + "'");
    options.settings = value;
  } else {
    throw UsageError("unknown flag " + flag);
  }
}

CommandLine parseCommandLine(const std::vector<std::string>& args) {
  CommandLine line;
  line.options.port = 2323;  // GRBL's telnet port 23 needs root
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i], value;
    if (flag == "--help" || flag == "-h") {
      line.help = true;
      continue;
    }
    if (flag == "--homing") {
      line.options.homing = true;
      continue;
    }
    if (flag.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + flag + "'");
    if (const size_t equals = flag.find('='); equals != std::string::npos) {
      value = flag.substr(equals + 1);
      flag = flag.substr(0, equals);
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else {
      throw UsageError(flag + " wants a value");
    }
    applyFlag(flag, value, line);
  }
  const bool grbl = line.options.flavor == "grbl";
  line.options.rx_buffer_bytes = line.rx_buffer_bytes.value_or(grbl ? 128 : 1024);
  line.options.planner_blocks = line.planner_blocks.value_or(grbl ? 15 : 100);
  return line;
}

std::string printable(const std::string& host) {
  return host.find(':') != std::string::npos ? "[" + host + "]" : host;
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine line;
  try {
    line = parseCommandLine({argv + 1, argv + argc});
    if (line.help) {
      std::cout << kUsage;
      return 0;
    }
    line.options.arm = shufa::control::readArm(
        line.arm_path.empty() ? shufa::control::defaultArmPath() : line.arm_path);
  } catch (const std::exception& error) {
    std::cerr << "shufa-armsim: " << error.what() << " (see --help)\n";
    return 2;
  }
  // Signals wait for sigwait here; the serving thread inherits the mask and never sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  try {
    shufa::armsim::Simulator simulator(line.options);
    simulator.start();
    std::cout << "shufa-armsim listening on tcp://" << printable(line.options.host) << ":"
              << simulator.port() << std::endl;
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    simulator.stop();
  } catch (const std::invalid_argument& error) {
    std::cerr << "shufa-armsim: " << error.what() << " (see --help)\n";
    return 2;
  } catch (const std::exception& error) {
    std::cerr << "shufa-armsim: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
