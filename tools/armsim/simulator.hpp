// shufa-armsim: a GRBL 1.1 controller for an arm of 4 to 6 joints (joints 1-6 as axes X Y Z A B
// C, in degrees), served over TCP to one client at a time. The default controller of the shufa
// server and the peer of the dispatch tests. docs/armsim.md describes what it models.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "control/kinematics.hpp"
#include "gcode.hpp"

namespace shufa::armsim {

struct SimulatorOptions {
  std::string host = "127.0.0.1";
  int port = 0;           // 0: any free port
  control::Arm arm;       // soft limits (deg = rad*180/pi) and max rates per axis X Y Z A B C =
                          // joints 1-6; empty: the arm file of control::defaultArmPath()
  double time_scale = 1;  // wall seconds per simulated second: 1 real time, 0.1 ten times
                          // faster, 0 = instantly
  int rx_buffer_bytes = 1024;
  int planner_blocks = 100;
  std::string flavor = "grblhal";  // or "grbl"
  std::string log_path;            // optional: joint log file (CSV)
  // "zero": the machine position is 0 on every axis at power-up, as a real controller's is,
  // though the arm rests at its home pose; no soft limits until homed. "home": it starts at
  // the home pose, soft limits on (an arm that needs no set-up).
  std::string power_on = "zero";
  bool homing = false;  // homing switches ($22=1): power up in Alarm until $H or $X
  // "defaults": the firmware's own max rates and accelerations ($110-$113 = 500 deg/min,
  // $120-$123 = 10 deg/s^2, grbl's and grblHAL's defaults); "arm": the arm file's.
  std::string settings = "defaults";
};

/// One executed motion block (the joints' physical end position): the number of its line (1-based
/// count of the lines the controller took from its receive buffer since start or soft reset: every
/// line, whatever its answer, so line N is the one the N-th ok/error answered) and its end position
/// and simulated duration (time in motion, feed holds not counted).
struct LoggedMove {
  long line = 0;
  Joints joints_deg{};  ///< The controller's axes; 0 beyond them.
  double duration_s = 0;
};

class Simulator {
 public:
  /// Throws std::invalid_argument for options out of range or an arm of fewer than 4 or more
  /// than 6 joints.
  explicit Simulator(SimulatorOptions options);
  ~Simulator();  // stops
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Binds and listens, then serves in its own thread; throws std::runtime_error naming the
  /// address when it cannot bind or the log file cannot be opened.
  void start();
  int port() const;  // the bound port
  void stop();

  std::vector<LoggedMove> log() const;  // thread-safe copy of the moves executed so far
  Joints position_deg() const;          // where the joints physically are now

  std::string received() const;           // tests: every byte clients sent (the last 4 MiB)
  void dropClient();                      // tests: close the current connection abruptly
  void setStalled(bool stalled);          // tests: stop reading and answering, socket kept open
  void injectError(long line, int code);  // tests: answer error:code instead of executing
                                          // the line with that number
  // Tests: answer error:code to the first line with this text (spaces and case ignored);
  // injectedLine() is then the number it had, else -1.
  void injectErrorOn(const std::string& line, int code);
  long injectedLine() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shufa::armsim
