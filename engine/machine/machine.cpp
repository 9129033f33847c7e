#include "machine/machine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <thread>

namespace shufa::machine {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
constexpr double kHomingWait_s = 120;  // A homing cycle on a slow seek rate takes a while.
constexpr double kJogSettle_s = 5;     // Beyond a jog's own duration, before giving up on Idle.
constexpr const char* kAxes[] = {"X", "Y", "Z", "A", "B", "C"};

std::string fixed3(double value) {
  char text[64];
  std::snprintf(text, sizeof text, "%.3f", std::abs(value) < 5e-4 ? 0.0 : value);
  return text;
}

std::string axisWords(const std::vector<double>& joints_deg) {
  std::string words;
  for (size_t j = 0; j < joints_deg.size() && j < 6; ++j)
    words += std::string(j ? " " : "") + kAxes[j] + fixed3(joints_deg[j]);
  return words;
}

bool sameValue(double a, double b) { return std::abs(a - b) <= 1e-3 * std::max(1.0, std::abs(b)); }

}  // namespace

std::vector<double> toRadians(const std::vector<double>& degrees) {
  std::vector<double> radians;
  for (double value : degrees) radians.push_back(value * kDeg);
  return radians;
}

std::vector<double> toDegrees(const std::vector<double>& radians) {
  std::vector<double> degrees;
  for (double value : radians) degrees.push_back(value / kDeg);
  return degrees;
}

std::string describeJoints(const std::vector<double>& joints_deg) {
  std::string text;
  for (size_t j = 0; j < joints_deg.size(); ++j)
    text += (j ? ", J" : "J") + std::to_string(j + 1) + " " + fixed3(joints_deg[j]);
  return text;
}

ControllerLimits limitsFromSettings(const std::map<int, double>& settings, int joints) {
  ControllerLimits limits;
  for (int j = 0; j < joints; ++j) {
    const auto rate = settings.find(110 + j), accel = settings.find(120 + j);
    if (rate == settings.end() || accel == settings.end())
      throw MachineRefused("the controller's $$ lacks $" + std::to_string(110 + j) + " or $" +
                           std::to_string(120 + j) + ": it drives fewer axes than the arm's " +
                           std::to_string(joints) + " joints");
    limits.max_rate_deg_s.push_back(rate->second / 60);
    limits.max_accel_deg_s2.push_back(accel->second);
  }
  return limits;
}

control::Arm withControllerLimits(const control::Arm& arm, const ControllerLimits& limits) {
  control::Arm limited = arm;
  for (size_t j = 0; j < limited.joints.size() && j < limits.max_rate_deg_s.size(); ++j) {
    limited.joints[j].max_velocity_rad_s = limits.max_rate_deg_s[j] * kDeg;
    limited.joints[j].max_acceleration_rad_s2 = limits.max_accel_deg_s2[j] * kDeg;
  }
  return limited;
}

Machine::Machine(std::unique_ptr<dispatch::Transport> transport, control::Arm arm,
                 control::PlanParams params, dispatch::StreamerParams streamer_params)
    : arm_(std::move(arm)),
      params_(std::move(params)),
      streamer_(std::make_unique<dispatch::Streamer>(std::move(transport), streamer_params)) {
  if (arm_.joints.empty() || arm_.joints.size() > 6)
    throw MachineRefused("an arm of 1 to 6 joints is needed, not " +
                         std::to_string(arm_.joints.size()));
}

dispatch::ControllerInfo Machine::connect() { return streamer_->connect(); }

MachineStatus Machine::status() {
  const dispatch::StatusReport report = streamer_->queryStatus();
  MachineStatus status;
  status.state = report.state;
  if (!report.work_pos.empty()) {
    status.joints_deg = report.work_pos;
    status.pose_source = "WPos";
    status.work_offset_deg =
        report.work_offset.empty() ? streamer_->workOffset() : report.work_offset;
  } else if (!report.work_offset.empty()) {
    status.work_offset_deg = report.work_offset;
    status.pose_source = "MPos - WCO";
  } else {
    // No WCO this time (it comes every 10-30 reports): the offset known since connecting
    // stands (it changes only by G10, G92 or $H, after which it is read again).
    status.work_offset_deg = streamer_->workOffset();
    status.pose_source = "MPos - " + streamer_->workOffsetSource();
  }
  status.machine_deg = dispatch::machinePosition(report, status.work_offset_deg);
  if (status.joints_deg.empty())
    status.joints_deg = dispatch::workPosition(report, status.work_offset_deg);
  if (status.joints_deg.size() != arm_.joints.size()) {
    status.range_problem = "the controller reports " + std::to_string(status.joints_deg.size()) +
                           " axes; the arm has " + std::to_string(arm_.joints.size()) + " joints";
    status.joints_deg.clear();
    return status;
  }
  const std::vector<double> q_rad = toRadians(status.joints_deg);
  status.tip = control::tipOnBoard(arm_, params_.board, q_rad);
  status.pen_down = status.tip.height_mm <= 0;
  status.range_problem = control::rangeProblem(arm_, q_rad);
  return status;
}

void Machine::requireIdle(const MachineStatus& status, const std::string& what) const {
  if (status.state == dispatch::MachineState::Alarm)
    throw MachineRefused("cannot " + what +
                         ": the controller is in Alarm (home it with shufa arm "
                         "home, or unlock it with shufa arm unlock)");
  if (status.state != dispatch::MachineState::Idle)
    throw MachineRefused("cannot " + what + ": the controller is " +
                         std::string(dispatch::toString(status.state)) + ", not Idle");
}

std::vector<double> Machine::knownJoints_deg(const MachineStatus& status) const {
  if (status.joints_deg.empty())
    throw MachineRefused("the arm's position is unknown: " + status.range_problem);
  return status.joints_deg;
}

dispatch::CommandAnswer Machine::require(const std::string& line, double wait_s) {
  dispatch::CommandAnswer answer = streamer_->command(line, wait_s);
  if (!answer.ok())
    throw MachineRefused("`" + line + "`: the controller answered " +
                         dispatch::describeResponse(answer.final));
  return answer;
}

void Machine::setPose(const std::vector<double>& joints_deg) {
  if (joints_deg.size() != arm_.joints.size())
    throw MachineRefused("a pose needs " + std::to_string(arm_.joints.size()) +
                         " joint values, not " + std::to_string(joints_deg.size()));
  if (const std::string problem = control::rangeProblem(arm_, toRadians(joints_deg));
      !problem.empty())
    throw MachineRefused("refusing the pose: " + problem);
  requireIdle(status(), "declare the pose");
  require("G10 L20 P1 " + axisWords(joints_deg));
  streamer_->workOffset(true);
}

void Machine::home() {
  if (!arm_.homing_switches)
    throw MachineRefused("arm " + arm_.name +
                         " has no homing switches (its arm file has no \"homing_switches\": "
                         "true): declare where it is with shufa arm set-pose instead");
  const MachineStatus before = status();
  if (before.state != dispatch::MachineState::Idle && before.state != dispatch::MachineState::Alarm)
    throw MachineRefused("cannot home: the controller is " +
                         std::string(dispatch::toString(before.state)));
  require("$H", kHomingWait_s);
  // Whatever machine position the firmware gives home, the work position reads the pose.
  setPose(toDegrees(arm_.home_rad));
}

std::string Machine::unlock() {
  dispatch::CommandAnswer answer = streamer_->command("$X");
  std::string warning =
      "unlocked with $X: the controller no longer checks the position it counts; if the arm "
      "was moved by hand or lost steps, declare its pose (set-pose) or home it";
  if (!answer.ok()) {
    // A limit alarm locks out everything but a reset.
    streamer_->reset();
    answer = require("$X");
    warning = "reset, then " + warning;
  }
  streamer_->workOffset(true);
  return warning;
}

std::vector<double> Machine::jointJogTarget(int joint, double by_deg, bool clamp_to_range) {
  if (joint < 0 || joint >= static_cast<int>(arm_.joints.size()))
    throw MachineRefused("the arm has joints 1 to " + std::to_string(arm_.joints.size()) +
                         ", not " + std::to_string(joint + 1));
  if (!std::isfinite(by_deg)) throw MachineRefused("a jog needs a finite step");
  const std::vector<double> from = knownJoints_deg(status());
  std::vector<double> to = from;
  to[joint] += by_deg;
  if (clamp_to_range) {
    constexpr double kInside_deg = 0.01;  // the 0.001 degree grid never rounds past the range
    const control::Joint& limits = arm_.joints[joint];
    to[joint] = std::clamp(to[joint], limits.min_rad / kDeg + kInside_deg,
                           limits.max_rad / kDeg - kInside_deg);
  }
  if (const std::string problem =
          control::checkJointMove(arm_, params_.board, toRadians(from), toRadians(to));
      !problem.empty())
    throw MachineRefused("refusing the jog: " + problem);
  return to;
}

std::vector<double> Machine::boardJogTarget(double du_mm, double dv_mm, double dh_mm) {
  if (!std::isfinite(du_mm) || !std::isfinite(dv_mm) || !std::isfinite(dh_mm))
    throw MachineRefused("a jog needs finite steps");
  const std::vector<double> from = knownJoints_deg(status());
  const auto target =
      control::jogTarget(arm_, params_.board, toRadians(from), {du_mm, dv_mm}, dh_mm);
  if (!target)
    throw MachineRefused(
        "refusing the jog: the tip's new place is out of reach within the "
        "joint limits");
  if (const std::string problem =
          control::checkJointMove(arm_, params_.board, toRadians(from), *target);
      !problem.empty())
    throw MachineRefused("refusing the jog: " + problem);
  return toDegrees(*target);
}

void Machine::jogTo(const std::vector<double>& target_deg, double speed_ratio, bool wait) {
  if (!(speed_ratio > 0 && speed_ratio <= 1)) throw MachineRefused("speed ratio is in (0, 1]");
  const MachineStatus now = status();
  if (now.state != dispatch::MachineState::Idle && now.state != dispatch::MachineState::Jog)
    requireIdle(now, "jog");
  const std::vector<double> from = knownJoints_deg(now);
  if (target_deg.size() != from.size()) throw MachineRefused("a jog target names every joint");
  if (const std::string problem =
          control::checkJointMove(arm_, params_.board, toRadians(from), toRadians(target_deg));
      !problem.empty())
    throw MachineRefused("refusing the jog: " + problem);
  double length = 0;
  for (size_t j = 0; j < from.size(); ++j) length += std::pow(target_deg[j] - from[j], 2);
  length = std::sqrt(length);
  if (length < 5e-4) return;
  // The jog's feed is along the joint vector: the joint that moves most for its limit sets it.
  double feed_deg_min = std::numeric_limits<double>::infinity(), duration_s = 0;
  for (size_t j = 0; j < from.size(); ++j) {
    const double step = std::abs(target_deg[j] - from[j]);
    if (step < 5e-4) continue;
    const double rate_deg_s = speed_ratio * arm_.joints[j].max_velocity_rad_s / kDeg;
    feed_deg_min = std::min(feed_deg_min, rate_deg_s * 60 * length / step);
    duration_s = std::max(duration_s, step / rate_deg_s);
  }
  require("$J=G90 G21 " + axisWords(target_deg) + " F" + fixed3(feed_deg_min));
  if (!wait) return;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(duration_s * 10 + kJogSettle_s);
  while (std::chrono::steady_clock::now() < deadline) {
    const dispatch::MachineState state = streamer_->queryStatus().state;
    if (state == dispatch::MachineState::Idle) return;
    if (state == dispatch::MachineState::Alarm)
      throw MachineRefused("the controller went into Alarm during the jog");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw MachineRefused("the jog did not end in time (the controller is still moving)");
}

void Machine::cancelJog() {
  if (!streamer_->cancelJog()) throw MachineRefused("not connected to the controller");
}

std::map<int, double> Machine::settings() { return dispatch::parseSettings(require("$$").lines); }

std::vector<SettingChange> Machine::configure() {
  requireIdle(status(), "configure the controller");
  const std::map<int, double> before = settings();
  std::vector<SettingChange> changes;
  for (size_t j = 0; j < arm_.joints.size(); ++j) {
    const int rate_key = 110 + static_cast<int>(j), accel_key = 120 + static_cast<int>(j);
    for (const auto& [key, value] :
         {std::pair{rate_key, arm_.joints[j].max_velocity_rad_s / kDeg * 60},
          std::pair{accel_key, arm_.joints[j].max_acceleration_rad_s2 / kDeg}}) {
      SettingChange change;
      change.key = key;
      if (const auto old = before.find(key); old != before.end()) change.old_value = old->second;
      change.new_value = std::round(value * 1000) / 1000;
      changes.push_back(change);
    }
  }
  for (const SettingChange& change : changes)
    if (!change.old_value || !sameValue(*change.old_value, change.new_value))
      require("$" + std::to_string(change.key) + "=" + fixed3(change.new_value));
  const std::map<int, double> after = settings();
  for (const SettingChange& change : changes) {
    const auto read = after.find(change.key);
    if (read == after.end() || !sameValue(read->second, change.new_value))
      throw MachineRefused("$" + std::to_string(change.key) + " reads back as " +
                           (read == after.end() ? std::string("nothing") : fixed3(read->second)) +
                           ", not " + fixed3(change.new_value) + " as written");
  }
  return changes;
}

double Machine::controllerDuration(const control::JointProgram& program) {
  const ControllerLimits limits =
      limitsFromSettings(settings(), static_cast<int>(arm_.joints.size()));
  return control::controllerDuration(withControllerLimits(arm_, limits), program);
}

dispatch::StreamResult Machine::park(const dispatch::ProgressCallback& progress, std::string* note,
                                     const std::vector<double>& to_deg) {
  return stream(parkLines(note, to_deg), progress);
}

std::vector<std::string> Machine::parkLines(std::string* note, const std::vector<double>& to_deg) {
  MachineStatus now = status();
  if (now.state == dispatch::MachineState::Alarm) {
    const std::string warning = unlock();
    if (note) *note = "the controller was in Alarm (a stop resets it while it moves); " + warning;
    now = status();
  }
  requireIdle(now, "park");
  control::JointProgram program;
  try {
    program = control::parkProgram(arm_, toRadians(knownJoints_deg(now)), params_,
                                   to_deg.empty() ? std::vector<double>{} : toRadians(to_deg));
  } catch (const control::PlanError& error) {
    throw MachineRefused(std::string("refusing to park: ") + error.what());
  }
  return control::toGcode(arm_, program);
}

dispatch::StreamResult Machine::stream(const std::vector<std::string>& lines,
                                       const dispatch::ProgressCallback& progress) {
  return streamer_->stream(lines, progress);
}

void Machine::stop() { streamer_->stop(); }

std::string_view toString(Remedy remedy) {
  switch (remedy) {
    case Remedy::None:
      return "none";
    case Remedy::Park:
      return "park";
    case Remedy::SetPose:
      return "set-pose";
    case Remedy::Unlock:
      return "unlock";
    case Remedy::Wait:
      return "wait";
  }
  return "none";
}

namespace {

JobStart refused(std::string problem, Remedy remedy) {
  JobStart start;
  start.problem = std::move(problem);
  start.remedy = remedy;
  return start;
}

}  // namespace

JobStart prepareJob(Machine& machine, const control::JointProgram& job, int from_stroke) {
  const control::Arm& arm = machine.arm();
  const MachineStatus now = machine.status();
  if (now.state == dispatch::MachineState::Alarm)
    return refused("the controller is in Alarm", Remedy::Unlock);
  if (now.state != dispatch::MachineState::Idle)
    return refused("the controller is " + std::string(dispatch::toString(now.state)) +
                       ", not Idle: a job starts from Idle",
                   Remedy::Wait);
  if (now.joints_deg.empty() || !now.range_problem.empty())
    return refused(now.range_problem, Remedy::SetPose);
  const std::vector<double> from_rad = toRadians(now.joints_deg);
  JobStart start;
  if (from_stroke >= 0) {
    try {
      start.program = control::resumeProgram(arm, job, from_rad, from_stroke, machine.params());
    } catch (const control::PlanError& error) {
      return refused(error.what(), Remedy::Park);
    }
  } else if (const auto first = control::checkFirstMove(arm, job, from_rad); !first.ok) {
    // Deeper than the pen can press: the controller counts from elsewhere (it powered up).
    return refused(first.message,
                   now.tip.height_mm < -arm.pen.max_depth_mm ? Remedy::SetPose : Remedy::Park);
  } else {
    start.program = job;
  }
  start.lines = control::toGcode(arm, start.program);
  start.planned_s = start.program.duration_s;
  try {
    start.controller_s = machine.controllerDuration(start.program);
  } catch (const std::exception& error) {
    start.limits_problem = error.what();
  }
  return start;
}

}  // namespace shufa::machine
