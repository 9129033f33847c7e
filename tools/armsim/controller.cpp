#include "controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace shufa::armsim {
namespace {

constexpr unsigned char kStatusQuery = '?';
constexpr unsigned char kFeedHold = '!';
constexpr unsigned char kCycleStart = '~';
constexpr unsigned char kSoftReset = 0x18;
constexpr unsigned char kJogCancel = 0x85;

constexpr double kForever = std::numeric_limits<double>::infinity();
constexpr double kLimitTolerance_deg = 1e-6;
constexpr double kLongestDeceleration_s = 2;
constexpr double kLongestWait_s = 3600;
// A client that reads nothing stalls the controller here, as a full TX buffer stalls GRBL.
constexpr size_t kOutputLimitBytes = 64 * 1024;
// GRBL's REPORT_WCO_REFRESH_IDLE_COUNT and _BUSY_COUNT: WCO comes every 10 or 30 reports.
constexpr int kWcoRefreshIdle = 10, kWcoRefreshBusy = 30;
constexpr int kAlarmHardLimit = 1, kAlarmSoftLimit = 2;

Joints plus(const Joints& a, const Joints& b) {
  Joints sum{};
  for (int axis = 0; axis < kAxes; ++axis) sum[axis] = a[axis] + b[axis];
  return sum;
}

Joints minus(const Joints& a, const Joints& b) {
  Joints difference{};
  for (int axis = 0; axis < kAxes; ++axis) difference[axis] = a[axis] - b[axis];
  return difference;
}

// GRBL's LINE_BUFFER_SIZE (80) and grblHAL's (257), less the terminator.
size_t maxLineChars(Flavor flavor) { return flavor == Flavor::kGrbl ? 79 : 256; }

std::string fixed(double value, int decimals) {
  char text[512];  // any double in %.3f fits
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

bool isRealtime(unsigned char byte) {
  // GRBL's serial ISR takes these and every extended-ASCII byte out of the stream.
  return byte >= 0x80 || byte == kStatusQuery || byte == kFeedHold || byte == kCycleStart ||
         byte == kSoftReset;
}

}  // namespace

Controller::Controller(ControllerConfig config, MoveListener on_move)
    : config_(config), on_move_(std::move(on_move)), last_advance_(Clock::now()) {
  // A real controller counts from 0 at power-up; the arm is wherever it was left (its home).
  const Joints machine_start = config_.power_on_homed ? config_.start_deg : Joints{};
  block_start_deg_ = parser_position_deg_ = machine_start;
  origin_deg_ = minus(config_.start_deg, machine_start);
  alarm_ = config_.homing_switches;  // GRBL with $22=1 powers up locked until $H or $X
  status_mask_ = config_.flavor == Flavor::kGrblHal ? 511 : 3;
}

// ---- the serial side -------------------------------------------------------------------------

void Controller::connect() {
  discard_output_ = false;
  emit(banner());
  if (alarm_) emit(needs_reset_ ? "[MSG:Reset to continue]" : "[MSG:'$H'|'$X' to unlock]");
}

void Controller::disconnect() {
  // The connection's receive buffer goes with it; what was already taken out keeps running.
  rx_.clear();
  line_.clear();
  line_overflow_ = in_parentheses_ = in_semicolon_ = last_was_cr_ = false;
  output_.clear();
  discard_output_ = true;
}

void Controller::receive(unsigned char byte) {
  if (isRealtime(byte)) {
    handleRealtime(byte);
    return;
  }
  // The main loop empties RX far faster than a wire fills it, so it takes each line as soon as
  // it is complete: only a blocked loop (planner full, dwell, sync) lets RX overflow, and then
  // the byte is lost as in GRBL's ISR.
  if (pushRx(static_cast<char>(byte))) {
    if (byte == '\n' || byte == '\r') service();
    return;
  }
  service();
  pushRx(static_cast<char>(byte));
}

void Controller::handleRealtime(unsigned char byte) {
  advanceToNow();
  switch (byte) {
    case kStatusQuery:
      if (!outputFull()) reportStatus();
      break;
    case kFeedHold:
      feedHold();
      break;
    case kCycleStart:
      cycleStart();
      break;
    case kSoftReset:
      softReset();
      break;
    case kJogCancel:
      if (jogging()) jogCancel();
      break;
    default:  // overrides and the rest: not modelled, never buffered
      break;
  }
}

bool Controller::pushRx(char byte) {
  if (static_cast<int>(rx_.size()) >= rxCapacity()) return false;
  rx_.push_back(byte);
  return true;
}

/// GRBL's protocol_main_loop line assembly: spaces, control bytes, block delete and comments
/// dropped, lower case raised, an overlong line flagged; `\r\n` counts as one line end.
bool Controller::takeLine(std::string& line, bool& overflow) {
  while (!rx_.empty()) {
    const char c = rx_.front();
    rx_.pop_front();
    const bool crlf = c == '\n' && last_was_cr_;
    last_was_cr_ = c == '\r';
    if (crlf) continue;
    if (c == '\n' || c == '\r') {
      line.swap(line_);
      overflow = line_overflow_;
      line_.clear();
      line_overflow_ = in_parentheses_ = in_semicolon_ = false;
      return true;
    }
    if (in_parentheses_) {
      in_parentheses_ = c != ')';
    } else if (in_semicolon_ || c <= ' ' || c == '/') {
      continue;
    } else if (c == '(') {
      in_parentheses_ = true;
    } else if (c == ';') {
      in_semicolon_ = true;
    } else if (line_.size() >= maxLineChars(config_.flavor)) {
      line_overflow_ = true;
    } else {
      line_.push_back(c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c);
    }
  }
  return false;
}

void Controller::service() {
  do {
    advanceToNow();
  } while (runProtocol());
}

bool Controller::runProtocol() {
  bool progressed = false;
  while (!outputFull()) {
    if (pending_) {
      if (!advancePending()) break;
      progressed = true;
      continue;
    }
    std::string line;
    bool overflow = false;
    if (!takeLine(line, overflow)) break;
    handleLine(line, overflow);
    progressed = true;
  }
  return progressed;
}

void Controller::handleLine(const std::string& line, bool overflow) {
  const long number = ++lines_taken_;
  if (const auto injected = injected_errors_.find(number); injected != injected_errors_.end()) {
    const int code = injected->second;
    injected_errors_.erase(injected);
    reply(code);
  } else if (const auto text = injected_texts_.find(line); text != injected_texts_.end()) {
    const int code = text->second;
    injected_texts_.erase(text);
    injected_at_ = number;
    reply(code);
  } else if (overflow) {
    reply(status::kOverflow);
  } else if (needs_reset_) {
    reply(status::kSystemGcLock);
  } else if (line.empty()) {
    reply(status::kOk);  // empty and comment lines: ok, for syncing, as GRBL does
  } else if (line.rfind("$J=", 0) == 0) {
    startJog(number, line.substr(3));
  } else if (line == "$H" && config_.homing_switches) {
    startHoming(number);
  } else if (line[0] == '$') {
    reply(systemCommand(line));
  } else if (alarm_ || jogging()) {
    reply(status::kSystemGcLock);
  } else {
    handleGcode(number, line);
  }
}

void Controller::handleGcode(long number, const std::string& line) {
  const ParseOutcome outcome = parseGcode(line, dialect(), modal_, parserPosition());
  if (outcome.error) {
    reply(outcome.error);
    return;
  }
  // GRBL checks soft limits when the line is parsed (mc_line), before it waits for room in
  // the planner; the alarm aborts the line, which gets no ok. Without soft limits the end
  // stops (hard limits) catch a move beyond the arm's travel; here when it is planned.
  if (const auto& target = outcome.line.target_deg) {
    if (!withinLimits(*target)) {
      raiseLimitAlarm(kAlarmSoftLimit);
      return;
    }
    if (!withinTravel(*target)) {
      raiseLimitAlarm(kAlarmHardLimit);
      return;
    }
  }
  if (outcome.line.set_g54_deg) g54_deg_ = *outcome.line.set_g54_deg;
  if (outcome.line.set_g92_deg) g92_deg_ = *outcome.line.set_g92_deg;
  if (outcome.line.set_g54_deg || outcome.line.set_g92_deg) wco_countdown_ = 0;
  modal_ = outcome.line.modal;
  PendingLine pending;
  pending.number = number;
  pending.parsed = outcome.line;
  pending.stage = outcome.line.dwell_s ? PendingLine::Stage::kSync : PendingLine::Stage::kPlan;
  pending_ = pending;
}

void Controller::startJog(long number, const std::string& words) {
  const bool may_jog =
      (planner_.empty() && hold_ == Hold::kNone && !alarm_) || (jogging() && hold_ == Hold::kNone);
  if (!may_jog) {
    reply(status::kIdleError);
    return;
  }
  const JogOutcome jog = parseJog(words, dialect(), modal_, parserPosition());
  if (jog.error || !withinLimits(jog.target_deg)) {
    reply(jog.error ? jog.error : status::kTravelExceeded);
    return;
  }
  if (!withinTravel(jog.target_deg)) {  // no soft limits: the jog runs into an end stop
    raiseLimitAlarm(kAlarmHardLimit);
    return;
  }
  PendingLine pending;
  pending.number = number;
  pending.jog = true;
  pending.parsed.target_deg = jog.target_deg;
  pending.parsed.feed = jog.feed_deg_min;
  pending_ = pending;
}

/// Runs the pending line as far as the machine lets it: a dwell waits for the planner to
/// empty, a motion for a free planner block, a program stop for the motion to end. The ok
/// goes out when the line is done, so a motion's ok means its block is in the planner.
bool Controller::advancePending() {
  using Stage = PendingLine::Stage;
  PendingLine& pending = *pending_;
  if (pending.stage == Stage::kHoming) {
    if (!planner_.empty()) return false;
    finishHoming();
    pending_.reset();
    reply(status::kOk);
    return true;
  }
  if (pending.stage == Stage::kSync) {
    if (!planner_.empty()) return false;
    pending.stage = Stage::kDwell;
    pending.dwell_left_s = *pending.parsed.dwell_s;
  }
  if (pending.stage == Stage::kDwell) {
    if (pending.dwell_left_s > 0) return false;
    pending.stage = Stage::kPlan;
  }
  if (pending.stage == Stage::kPlan) {
    if (const auto& target = pending.parsed.target_deg) {
      if (static_cast<int>(planner_.size()) >= config_.planner_blocks) return false;
      const double nominal_s = blockDuration(parser_position_deg_, *target, pending.parsed.rapid,
                                             pending.parsed.inverse_time, pending.parsed.feed);
      plan(*target, nominal_s, pending.number, pending.jog);
    }
    pending.stage = Stage::kFlow;
  }
  if (pending.parsed.flow != ProgramFlow::kNone) {
    if (!planner_.empty()) return false;
    if (pending.parsed.flow == ProgramFlow::kPause)
      hold_ = Hold::kHeld;
    else
      endProgram();
  }
  pending_.reset();
  reply(status::kOk);
  return true;
}

void Controller::reply(int error) { emit(error ? "error:" + std::to_string(error) : "ok"); }

void Controller::emit(const std::string& line) {
  if (discard_output_) return;
  output_ += line;
  output_ += "\r\n";  // GRBL ends every line it sends with \r\n
}

bool Controller::outputFull() const { return output_.size() >= kOutputLimitBytes; }

// ---- $ commands ------------------------------------------------------------------------------

int Controller::systemCommand(const std::string& line) {
  const std::string command = line.substr(1);
  if (command.empty() || (command == "HELP" && config_.flavor == Flavor::kGrblHal)) {
    emit("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]");
    return status::kOk;
  }
  if (command == "G") {
    reportModes();
    return status::kOk;
  }
  if (command == "$") {
    if (!planner_.empty() || hold_ != Hold::kNone) return status::kIdleError;
    reportSettings();
    return status::kOk;
  }
  // The rest needs Idle or Alarm, as in GRBL.
  if (!planner_.empty() || hold_ != Hold::kNone) return status::kIdleError;
  if (command == "I") {
    reportBuildInfo();
  } else if (command == "#") {
    reportParameters();
  } else if (command == "N") {
    emit("$N0=");
    emit("$N1=");
  } else if (command == "X") {
    if (alarm_) emit("[MSG:Caution: Unlocked]");
    alarm_ = false;
  } else if (command == "H") {
    return status::kSettingDisabled;  // no homing switches: $22=0
  } else if (command.find('=') != std::string::npos) {
    return writeSetting(command);
  } else {
    return status::kInvalidStatement;
  }
  return status::kOk;
}

/// `$N=V` for the settings that shape motion and reports: $10 (report mask), $110-$113 (max
/// rate, degrees per minute), $120-$123 (acceleration, degrees/s^2). Kept until the process
/// ends, over resets, as GRBL keeps them in EEPROM. The others are fixed here: error:3.
int Controller::writeSetting(const std::string& command) {
  const size_t equals = command.find('=');
  const std::string key = command.substr(0, equals), text = command.substr(equals + 1);
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(value)) return status::kBadNumberFormat;
  if (value < 0) return status::kNegativeValue;
  if (key == "10") {
    status_mask_ = static_cast<int>(value);
    return status::kOk;
  }
  const bool per_axis = key.size() == 3 && key[0] == '1' && (key[1] == '1' || key[1] == '2') &&
                        key[2] >= '0' && key[2] < '0' + axes();
  if (!per_axis) return status::kInvalidStatement;
  if (value <= 0) return status::kNegativeValue;
  const int axis = key[2] - '0';
  if (key[1] == '1')
    config_.max_rate_deg_s[axis] = value / 60;
  else
    config_.max_accel_deg_s2[axis] = value;
  return status::kOk;
}

/// $H: the homing cycle runs to the switches (the arm file's home) and sets the machine
/// position there; its ok comes when it is done, as GRBL's does.
void Controller::startHoming(long number) {
  if (!planner_.empty() || hold_ != Hold::kNone) {
    reply(status::kIdleError);
    return;
  }
  needs_reset_ = alarm_ = false;
  const Joints target = minus(config_.start_deg, origin_deg_);
  double duration_s = 0;
  for (int axis = 0; axis < kAxes; ++axis)
    duration_s = std::max(duration_s, std::abs(target[axis] - parser_position_deg_[axis]) /
                                          (config_.homing_rate_deg_min / 60));
  PendingLine pending;
  pending.number = number;
  pending.stage = PendingLine::Stage::kHoming;
  pending_ = pending;
  if (duration_s > 0) plan(target, duration_s, number, false, true);
}

void Controller::finishHoming() {
  block_start_deg_ = parser_position_deg_ = config_.start_deg;
  origin_deg_ = Joints{};
  config_.power_on_homed = true;  // from now on the machine position is calibrated
  wco_countdown_ = 0;
}

void Controller::reportBuildInfo() {
  const std::string buffers =
      std::to_string(config_.planner_blocks) + "," + std::to_string(config_.rx_buffer_bytes);
  if (config_.flavor == Flavor::kGrbl) {
    emit("[VER:1.1h.20190830:]");
    emit("[OPT:V," + buffers + "]");
    return;
  }
  emit("[VER:1.1f.20240101:]");
  emit("[OPT:VNML+," + buffers + "," + std::to_string(axes()) + ",0]");
  emit("[AXS:" + std::to_string(axes()) + ":" + std::string("XYZABC").substr(0, axes()) + "]");
  emit("[FIRMWARE:shufa-armsim]");
}

void Controller::reportSettings() {
  for (const char* fixed_setting : {"$0=10", "$1=25", "$2=0", "$3=0", "$4=0", "$5=0", "$6=0"})
    emit(fixed_setting);
  emit("$10=" + std::to_string(status_mask_));
  for (const char* fixed_setting : {"$11=0.010", "$12=0.002", "$13=0"}) emit(fixed_setting);
  emit(std::string("$20=") + (softLimits() ? "1" : "0"));
  emit("$21=0");
  emit(std::string("$22=") + (config_.homing_switches ? "1" : "0"));
  for (const char* fixed_setting : {"$23=0", "$24=25.000"}) emit(fixed_setting);
  emit("$25=" + fixed(config_.homing_rate_deg_min, 3));
  for (const char* fixed_setting : {"$26=250", "$27=1.000", "$30=1000", "$31=0", "$32=0"})
    emit(fixed_setting);
  auto per_axis = [&](int first, auto value_of) {
    for (int axis = 0; axis < axes(); ++axis)
      emit("$" + std::to_string(first + axis) + "=" + fixed(value_of(axis), 3));
  };
  per_axis(100, [](int) { return 250.0; });  // steps per degree: not modelled
  per_axis(110, [&](int axis) { return config_.max_rate_deg_s[axis] * 60; });
  per_axis(120, [&](int axis) { return config_.max_accel_deg_s2[axis]; });
  per_axis(130, [&](int axis) { return config_.max_deg[axis] - config_.min_deg[axis]; });
}

void Controller::reportModes() {
  const bool hal = config_.flavor == Flavor::kGrblHal;
  const char* motion = modal_.motion == MotionMode::kRapid    ? "G0"
                       : modal_.motion == MotionMode::kLinear ? "G1"
                                                              : "G80";
  emit(std::string("[GC:") + motion + " G54 G17 G21 " + (modal_.relative ? "G91" : "G90") + " " +
       (modal_.inverse_time ? "G93" : "G94") + (hal ? " G40 G49 G98 G50" : "") + " M5 M9 T0 F" +
       fixed(modal_.feed, 0) + (hal ? " S0.]" : " S0]"));
}

void Controller::reportParameters() {
  const std::string zeros = formatJoints(Joints{});
  emit("[G54:" + formatJoints(g54_deg_) + "]");
  for (const char* name : {"G55", "G56", "G57", "G58", "G59", "G28", "G30"})
    emit(std::string("[") + name + ":" + zeros + "]");
  emit("[G92:" + formatJoints(g92_deg_) + "]");
  emit("[TLO:0.000]");
  emit("[PRB:" + zeros + ":0]");
}

void Controller::reportStatus() {
  const int free_blocks = config_.planner_blocks - static_cast<int>(planner_.size());
  const int free_rx = rxCapacity() - static_cast<int>(rx_.size());
  const bool machine = status_mask_ & 1;
  std::string report =
      "<" + stateName() + (machine ? "|MPos:" : "|WPos:") +
      formatJoints(machine ? position_deg() : minus(position_deg(), workOffset())) +
      "|Bf:" + std::to_string(free_blocks) + "," + std::to_string(free_rx) +
      "|FS:" + fixed(speedNow_deg_min(), 0) + ",0";
  if (wco_countdown_ > 0) {
    --wco_countdown_;
  } else {
    report += "|WCO:" + formatJoints(workOffset());
    wco_countdown_ = (planner_.empty() ? kWcoRefreshIdle : kWcoRefreshBusy) - 1;
  }
  emit(report + ">");
}

std::string Controller::stateName() const {
  if (alarm_) return "Alarm";
  if (homing()) return "Home";
  if (hold_ == Hold::kDecelerating) return "Hold:1";
  if (hold_ == Hold::kHeld) return "Hold:0";
  if (jogging()) return "Jog";
  return planner_.empty() ? "Idle" : "Run";
}

std::string Controller::banner() const {
  return config_.flavor == Flavor::kGrbl ? "Grbl 1.1h ['$' for help]"
                                         : "GrblHAL 1.1f ['$' or '$HELP' for help]";
}

std::string Controller::formatJoints(const Joints& joints_deg) const {
  std::string text;
  for (int axis = 0; axis < axes(); ++axis) {
    if (axis) text += ",";
    text += fixed(joints_deg[axis], 3);
  }
  return text;
}

// ---- motion ----------------------------------------------------------------------------------

void Controller::advanceToNow() {
  const Clock::time_point now = Clock::now();
  const double wall_s = std::chrono::duration<double>(now - last_advance_).count();
  last_advance_ = now;
  advance(config_.time_scale > 0 ? wall_s / config_.time_scale : kForever);
}

void Controller::advance(double dt_s) {
  if (pending_ && pending_->stage == PendingLine::Stage::kDwell) pending_->dwell_left_s -= dt_s;
  advanceMotion(dt_s);
}

/// A feed hold slows the motion linearly to rest over decel_total_s_; block time then runs
/// at (1 - t/T) of the clock, which integrates to t - t^2/2T.
void Controller::advanceMotion(double dt_s) {
  while (dt_s > 0 && !planner_.empty() && hold_ != Hold::kHeld) {
    if (hold_ != Hold::kDecelerating) {
      advanceBlocks(dt_s);
      break;
    }
    const double step_s = std::min(dt_s, decel_total_s_ - decel_elapsed_s_);
    const double t0 = decel_elapsed_s_, t1 = t0 + step_s;
    advanceBlocks(step_s - (t1 * t1 - t0 * t0) / (2 * decel_total_s_));
    decel_elapsed_s_ = t1;
    dt_s -= step_s;
    if (decel_elapsed_s_ >= decel_total_s_) hold_ = Hold::kHeld;
  }
  if (planner_.empty() && hold_ == Hold::kDecelerating) hold_ = Hold::kHeld;
}

void Controller::advanceBlocks(double block_time_s) {
  while (!planner_.empty()) {
    const double left_s = planner_.front().duration_s - block_elapsed_s_;
    if (block_time_s < left_s) {
      block_elapsed_s_ += block_time_s;
      return;
    }
    block_time_s -= left_s;
    completeFrontBlock();
  }
}

void Controller::completeFrontBlock() {
  const Block block = planner_.front();
  planner_.pop_front();
  block_start_deg_ = block.target_deg;
  block_elapsed_s_ = 0;
  if (on_move_) on_move_(block.line, plus(block.target_deg, origin_deg_), block.duration_s);
}

void Controller::plan(const Joints& target_deg, double nominal_duration_s, long line, bool jog,
                      bool homing) {
  const Joints from_deg = parser_position_deg_;
  parser_position_deg_ = target_deg;
  if (target_deg == from_deg) return;  // GRBL's planner drops zero-length blocks
  Block block;
  block.target_deg = target_deg;
  block.line = line;
  block.jog = jog;
  block.homing = homing;
  for (int axis = 0; axis < kAxes; ++axis) {
    block.unit[axis] = target_deg[axis] - from_deg[axis];
    block.length_deg += block.unit[axis] * block.unit[axis];
  }
  block.length_deg = std::sqrt(block.length_deg);
  block.accel_deg_s2 = kForever;
  for (int axis = 0; axis < kAxes; ++axis) {
    block.unit[axis] /= block.length_deg;
    // GRBL's limit_value_by_axis_maximum: no axis beyond its own acceleration.
    if (block.unit[axis] != 0 && config_.max_accel_deg_s2[axis] > 0)
      block.accel_deg_s2 =
          std::min(block.accel_deg_s2, config_.max_accel_deg_s2[axis] / std::abs(block.unit[axis]));
  }
  block.nominal_deg_s = nominal_duration_s > 0 ? block.length_deg / nominal_duration_s : kForever;
  block.max_entry_deg_s = planner_.empty() ? 0 : junctionSpeed(planner_.back(), block);
  planner_.push_back(block);
  replan();
}

/// GRBL's junction deviation: the fastest the path may turn from `before` to `after` with
/// the tool within $11 of the corner, and no faster than either block's cruise.
double Controller::junctionSpeed(const Block& before, const Block& after) const {
  double cos_theta = 0;
  for (int axis = 0; axis < kAxes; ++axis) cos_theta -= before.unit[axis] * after.unit[axis];
  const double slower = std::min(before.nominal_deg_s, after.nominal_deg_s);
  if (cos_theta > 0.999999) return 0;        // a reversal: stop
  if (cos_theta < -0.999999) return slower;  // straight on
  const double sin_half = std::sqrt(0.5 * (1 - cos_theta));
  const double accel = std::min(before.accel_deg_s2, after.accel_deg_s2);
  if (!std::isfinite(accel)) return slower;
  return std::min(slower,
                  std::sqrt(accel * config_.junction_deviation_deg * sin_half / (1 - sin_half)));
}

/// GRBL's planner_recalculate: backward from the last block (which ends at rest), each
/// entry no faster than the block can brake from; forward from the executing block (whose
/// entry is history), no faster than the one before can reach; then every duration.
void Controller::replan() {
  const size_t count = planner_.size();
  double exit_deg_s = 0;
  for (size_t i = count; i-- > 1;) {
    Block& block = planner_[i];
    block.entry_deg_s =
        std::min(block.max_entry_deg_s,
                 std::sqrt(exit_deg_s * exit_deg_s + 2 * block.accel_deg_s2 * block.length_deg));
    exit_deg_s = block.entry_deg_s;
  }
  for (size_t i = 1; i < count; ++i) {
    const Block& before = planner_[i - 1];
    planner_[i].entry_deg_s =
        std::min(planner_[i].entry_deg_s, std::sqrt(before.entry_deg_s * before.entry_deg_s +
                                                    2 * before.accel_deg_s2 * before.length_deg));
  }
  for (size_t i = 0; i < count; ++i) {
    Block& block = planner_[i];
    const double entry = block.entry_deg_s, exit = i + 1 < count ? planner_[i + 1].entry_deg_s : 0;
    const double top = block.nominal_deg_s, accel = block.accel_deg_s2, length = block.length_deg;
    if (!std::isfinite(accel)) {
      block.duration_s = std::isfinite(top) ? length / top : 0;
      continue;
    }
    // A trapezoid, or a triangle when the block is too short to reach its cruise.
    const double peak = std::sqrt((2 * accel * length + entry * entry + exit * exit) / 2);
    if (peak <= top) {
      block.duration_s = (2 * peak - entry - exit) / accel;
    } else {
      const double ramps = (2 * top * top - entry * entry - exit * exit) / (2 * accel);
      block.duration_s = (2 * top - entry - exit) / accel + (length - ramps) / top;
    }
  }
}

/// The block's time at its nominal speed: G0 as fast as the slowest axis allows; G1 at F
/// along the X Y Z A vector (G94) or in 60/F seconds (G93), clamped by every axis's max
/// rate as GRBL clamps the block's rate. plan() adds the ramps.
double Controller::blockDuration(const Joints& from_deg, const Joints& to_deg, bool rapid,
                                 bool inverse_time, double feed) const {
  double length_sq = 0, slowest_axis_s = 0;
  for (int axis = 0; axis < kAxes; ++axis) {
    const double distance_deg = std::abs(to_deg[axis] - from_deg[axis]);
    length_sq += distance_deg * distance_deg;
    if (config_.max_rate_deg_s[axis] > 0)
      slowest_axis_s = std::max(slowest_axis_s, distance_deg / config_.max_rate_deg_s[axis]);
  }
  if (rapid) return slowest_axis_s;
  const double nominal_s = inverse_time ? 60 / feed : std::sqrt(length_sq) / (feed / 60);
  return std::max(nominal_s, slowest_axis_s);
}

bool Controller::withinLimits(const Joints& target_deg) const {
  return !softLimits() || withinTravel(target_deg);
}

bool Controller::withinTravel(const Joints& machine_target_deg) const {
  const Joints target_deg = plus(machine_target_deg, origin_deg_);
  for (int axis = 0; axis < axes(); ++axis) {
    if (target_deg[axis] < config_.min_deg[axis] - kLimitTolerance_deg ||
        target_deg[axis] > config_.max_deg[axis] + kLimitTolerance_deg)
      return false;
  }
  return true;
}

Joints Controller::true_position_deg() const { return plus(position_deg(), origin_deg_); }

Controller::Motion Controller::frontMotionAt(double elapsed_s) const {
  const Block& block = planner_.front();
  const double entry = block.entry_deg_s;
  const double exit = planner_.size() > 1 ? planner_[1].entry_deg_s : 0;
  const double accel = block.accel_deg_s2, length = block.length_deg;
  if (block.duration_s <= 0) return {length, 0};
  if (!std::isfinite(accel))
    return {length * std::min(1.0, elapsed_s / block.duration_s), length / block.duration_s};
  const double peak = std::min(block.nominal_deg_s,
                               std::sqrt((2 * accel * length + entry * entry + exit * exit) / 2));
  const double t1 = (peak - entry) / accel, t3 = (peak - exit) / accel;
  const double t2 = std::max(0.0, block.duration_s - t1 - t3);
  const double d1 = (entry + peak) / 2 * t1, d2 = peak * t2;
  Motion motion;
  if (elapsed_s < t1) {
    motion = {entry * elapsed_s + accel * elapsed_s * elapsed_s / 2, entry + accel * elapsed_s};
  } else if (elapsed_s < t1 + t2) {
    motion = {d1 + peak * (elapsed_s - t1), peak};
  } else {
    const double braking = std::min(elapsed_s - t1 - t2, t3);
    motion = {d1 + d2 + peak * braking - accel * braking * braking / 2, peak - accel * braking};
  }
  motion.distance_deg = std::clamp(motion.distance_deg, 0.0, length);
  return motion;
}

Joints Controller::position_deg() const {
  if (planner_.empty()) return block_start_deg_;
  const Block& block = planner_.front();
  const double fraction = frontMotionAt(block_elapsed_s_).distance_deg / block.length_deg;
  Joints position = block_start_deg_;
  for (int axis = 0; axis < kAxes; ++axis)
    position[axis] += (block.target_deg[axis] - block_start_deg_[axis]) * fraction;
  return position;
}

double Controller::speedNow_deg_min() const {
  if (!moving() || planner_.front().duration_s <= 0) return 0;
  double speed = frontMotionAt(block_elapsed_s_).speed_deg_s * 60;
  if (hold_ == Hold::kDecelerating) speed *= 1 - decel_elapsed_s_ / decel_total_s_;
  return speed;
}

double Controller::decelerationTime_s() const {
  const Block& block = planner_.front();
  if (block.duration_s <= 0) return 0;
  double longest_s = 0;
  const double speed_deg_s = frontMotionAt(block_elapsed_s_).speed_deg_s;
  for (int axis = 0; axis < kAxes; ++axis) {
    if (config_.max_accel_deg_s2[axis] <= 0) continue;
    longest_s = std::max(longest_s,
                         std::abs(block.unit[axis]) * speed_deg_s / config_.max_accel_deg_s2[axis]);
  }
  return std::min(longest_s, kLongestDeceleration_s);
}

std::optional<Controller::Clock::duration> Controller::untilNextEvent() const {
  std::optional<double> next_s;
  // A finished dwell is no event: the protocol takes it up at once, unless it is frozen.
  if (pending_ && pending_->stage == PendingLine::Stage::kDwell && pending_->dwell_left_s > 0)
    next_s = pending_->dwell_left_s;
  if (moving()) {
    double block_left_s = planner_.front().duration_s - block_elapsed_s_;
    if (hold_ == Hold::kDecelerating)
      block_left_s = std::min(block_left_s, decel_total_s_ - decel_elapsed_s_);
    next_s = std::min(next_s.value_or(kForever), std::max(0.0, block_left_s));
  }
  if (!next_s) return std::nullopt;
  // Capped: a block of 1e30 s (F0.000001) must not overflow the clock's nanoseconds.
  const double wall_s =
      config_.time_scale > 0 ? std::min(*next_s * config_.time_scale, kLongestWait_s) : 0;
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wall_s));
}

void Controller::stopMotionNow() {
  block_start_deg_ = position_deg();
  planner_.clear();
  block_elapsed_s_ = 0;
  parser_position_deg_ = block_start_deg_;
  hold_ = Hold::kNone;
  decel_total_s_ = decel_elapsed_s_ = 0;
}

void Controller::feedHold() {
  if (alarm_) return;
  if (jogging()) {
    jogCancel();  // GRBL cancels a jog on a feed hold
    return;
  }
  if (hold_ != Hold::kNone) return;
  decel_total_s_ = planner_.empty() ? 0 : decelerationTime_s();
  decel_elapsed_s_ = 0;
  hold_ = decel_total_s_ > 0 ? Hold::kDecelerating : Hold::kHeld;
}

void Controller::cycleStart() {
  // GRBL resumes only a completed hold: a `~` during Hold:1 is ignored.
  if (hold_ == Hold::kHeld) hold_ = Hold::kNone;
}

void Controller::jogCancel() {
  stopMotionNow();
  if (pending_ && pending_->jog) {  // a jog line waiting for room is accepted and dropped
    pending_.reset();
    reply(status::kOk);
  }
}

void Controller::softReset() {
  const bool was_moving = moving() || homing();
  stopMotionNow();
  if (was_moving) {
    emit("ALARM:3");  // reset while in motion: position kept, but GRBL insists on $X
    alarm_ = true;
  }
  needs_reset_ = false;
  pending_.reset();
  rx_.clear();
  line_.clear();
  line_overflow_ = in_parentheses_ = in_semicolon_ = last_was_cr_ = false;
  modal_ = ModalState{};
  lines_taken_ = 0;
  emit("");
  emit(banner());
  if (alarm_) emit("[MSG:'$H'|'$X' to unlock]");
}

void Controller::raiseLimitAlarm(int code) {
  stopMotionNow();
  pending_.reset();
  alarm_ = needs_reset_ = true;
  emit("ALARM:" + std::to_string(code));
  emit("[MSG:Reset to continue]");
}

void Controller::endProgram() {
  // M2/M30 as GRBL: G1 G90 G94 again; a G93 feed means nothing in G94.
  if (modal_.inverse_time) modal_.feed = 0;
  modal_.motion = MotionMode::kLinear;
  modal_.relative = false;
  modal_.inverse_time = false;
  emit("[MSG:Pgm End]");
}

}  // namespace shufa::armsim
