// Machine control: what a G-code sender offers besides streaming a job, for a GRBL 1.1 arm
// (grbl, grblHAL, FluidNC): its state and pose, declaring the pose (G10 L20), homing ($H),
// unlocking ($X), jogs checked against the arm before they are sent ($J=), the controller's
// rates and accelerations set from the arm file ($11x/$12x), and lift-and-park from
// wherever the arm stopped. Joint values are degrees in work coordinates (G54), which is
// what jobs are written in (docs/machine.md).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "control/kinematics.hpp"
#include "control/plan.hpp"
#include "control/recovery.hpp"
#include "dispatch/dispatch.hpp"

namespace shufa::machine {

/// A refusal (nothing was sent, or the controller refused): a jog beyond a limit, homing
/// without switches, a pose out of range, a controller in a state that forbids the command.
class MachineRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The controller's own motion limits, per joint, as `$$` gives them ($110-$113 in degrees
/// per minute here, $120-$123 in degrees/s^2).
struct ControllerLimits {
  std::vector<double> max_rate_deg_s;
  std::vector<double> max_accel_deg_s2;
};

/// Reads the limits of `joints` axes from `$$`; throws MachineRefused naming a missing setting.
ControllerLimits limitsFromSettings(const std::map<int, double>& settings, int joints);

/// The arm with its velocity and acceleration limits replaced by the controller's.
control::Arm withControllerLimits(const control::Arm& arm, const ControllerLimits& limits);

/// What the controller says and where shufa believes the arm is.
struct MachineStatus {
  dispatch::MachineState state = dispatch::MachineState::Unknown;
  std::vector<double> joints_deg;       ///< Work coordinates; empty when unknown.
  std::vector<double> machine_deg;      ///< MPos; empty when only WPos came.
  std::vector<double> work_offset_deg;  ///< WCO or `$#`'s G54 + G92.
  /// Where the joint values came from: "WPos" (reported), "MPos - WCO" or "MPos - $#".
  std::string pose_source;
  control::TipOnBoard tip;    ///< Valid when joints_deg is.
  bool pen_down = false;      ///< The tip touches or presses into the board.
  std::string range_problem;  ///< Non-empty when a joint reads outside its range.
};

/// One controller setting changed by configure().
struct SettingChange {
  int key = 0;
  std::optional<double> old_value;
  double new_value = 0;
};

/// One controller, one connection. Not thread-safe, except for stop(), which may be called
/// from any thread while a park or job streams.
class Machine {
 public:
  Machine(std::unique_ptr<dispatch::Transport> transport, control::Arm arm,
          control::PlanParams params = {}, dispatch::StreamerParams streamer_params = {});

  /// Connects and wakes the controller; throws dispatch::DispatchError when nothing answers.
  dispatch::ControllerInfo connect();

  MachineStatus status();

  /// Declares where the arm really is, without moving it (`G10 L20 P1`): the work position
  /// then reads `joints_deg`. Refused outside the joints' ranges or while not Idle.
  void setPose(const std::vector<double>& joints_deg);

  /// `$H` (the arm file must say it has homing switches), then declares the home pose.
  void home();

  /// `$X`; after a limit alarm that only a reset clears, a soft reset first. Returns the
  /// warning to show: the position the controller counted is not checked by it.
  std::string unlock();

  /// The end of a jog of one joint (0-based) by `by_deg`, or of the tip by (du, dv) on the
  /// board and dh off it; checked (checkJointMove); throws MachineRefused naming the joint
  /// and limit or the depth. Nothing is sent. `clamp_to_range` stops a joint jog at the
  /// joint's range instead (a jog held until released).
  std::vector<double> jointJogTarget(int joint, double by_deg, bool clamp_to_range = false);
  std::vector<double> boardJogTarget(double du_mm, double dv_mm, double dh_mm);
  /// Sends the jog (`$J=G90 ...` in work coordinates) at `speed_ratio` of the slowest moving
  /// joint's velocity limit; with `wait`, returns when the controller is Idle again.
  void jogTo(const std::vector<double>& target_deg, double speed_ratio = 0.25, bool wait = true);
  /// Realtime jog cancel (0x85).
  void cancelJog();

  /// The controller's `$$`.
  std::map<int, double> settings();
  /// Writes the arm file's per-joint max rate and acceleration ($11x, $12x), reads them back;
  /// returns what changed (all keys, old and new). Throws MachineRefused when a value does not
  /// read back as written.
  std::vector<SettingChange> configure();

  /// How long the controller will take for the program's timed moves under its own limits
  /// (control::controllerDuration with `$$`'s rates and accelerations).
  double controllerDuration(const control::JointProgram& program);

  /// Lift the pen along the board's normal, then go home (or `to_deg`), planned and
  /// preflighted like a job, then streamed. In Alarm it unlocks first and says so in `note`.
  dispatch::StreamResult park(const dispatch::ProgressCallback& progress = {},
                              std::string* note = nullptr, const std::vector<double>& to_deg = {});
  /// The lines park() streams, from where the arm is now (unlocking first, as park does).
  std::vector<std::string> parkLines(std::string* note = nullptr,
                                     const std::vector<double>& to_deg = {});

  /// Streams lines (a job) through this connection.
  dispatch::StreamResult stream(const std::vector<std::string>& lines,
                                const dispatch::ProgressCallback& progress = {});
  /// Ends a park or job now (feed hold, soft reset); any thread.
  void stop();

  const control::Arm& arm() const { return arm_; }
  const control::PlanParams& params() const { return params_; }
  dispatch::Streamer& streamer() { return *streamer_; }

 private:
  dispatch::CommandAnswer require(const std::string& line, double wait_s = 0);
  std::vector<double> knownJoints_deg(const MachineStatus& status) const;
  void requireIdle(const MachineStatus& status, const std::string& what) const;

  control::Arm arm_;
  control::PlanParams params_;
  std::unique_ptr<dispatch::Streamer> streamer_;
};

/// What to do before a job may start.
enum class Remedy {
  None,
  Park,     ///< The pen is on (or near) the board: lift it and park (or resume from a stroke).
  SetPose,  ///< The controller counts from somewhere else: declare the pose, or home.
  Unlock,   ///< The controller is in Alarm.
  Wait,     ///< The arm is still moving (or held): a job starts from Idle.
};
std::string_view toString(Remedy remedy);

/// A job made ready to stream from where the arm is now.
struct JobStart {
  control::JointProgram program;  ///< What goes out: the job, or its re-entry at a stroke.
  std::vector<std::string> lines;
  std::string problem;  ///< Non-empty: nothing may be sent, and why.
  Remedy remedy = Remedy::None;
  double planned_s = 0;        ///< program.duration_s.
  double controller_s = 0;     ///< Under the controller's own limits; 0 when unknown.
  std::string limits_problem;  ///< Why the controller's limits could not be read.
  /// Whether the controller will take more than 10% longer than planned.
  bool slowed() const { return controller_s > 1.1 * planned_s; }
};

/// Reads the arm's pose and makes `job` ready: its first move checked from there, or
/// (`from_stroke` >= 0, 0-based) its re-entry at that stroke planned (resumeProgram), and
/// the controller's own limits compared with the plan. A problem is returned, never thrown;
/// a controller that stops answering throws dispatch::DispatchError.
JobStart prepareJob(Machine& machine, const control::JointProgram& job, int from_stroke = -1);

/// Joint values in degrees / radians.
std::vector<double> toRadians(const std::vector<double>& degrees);
std::vector<double> toDegrees(const std::vector<double>& radians);

/// "J1 0.000, J2 -60.000, ...": joint values for messages.
std::string describeJoints(const std::vector<double>& joints_deg);

}  // namespace shufa::machine
