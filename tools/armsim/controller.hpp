// The simulated GRBL 1.1 controller without any socket: bytes in, response bytes out, motion in
// simulated time. Not thread-safe: the Simulator calls it under its one mutex.
//
// Its parts follow GRBL's: the serial ISR (receive: realtime bytes picked out, the rest into a
// bounded RX ring, dropped when it is full), the protocol main loop (runProtocol: one line out
// of RX at a time into the line assembler, executed, blocked while the planner is full), the
// planner (a queue of blocks) and the stepper (advance: blocks run one after the other).
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "gcode.hpp"

namespace shufa::armsim {

struct ControllerConfig {
  Flavor flavor = Flavor::kGrblHal;
  int axes = 4;                // grbl: 3; grblHAL: the arm's joints (4 to 6)
  int rx_buffer_bytes = 1024;  // the ring holds one byte less, as GRBL's does
  int planner_blocks = 100;
  double time_scale = 1;  // wall seconds per simulated second; 0: instantly
  Joints min_deg{}, max_deg{};
  Joints max_rate_deg_s{};    // <= 0: unlimited
  Joints max_accel_deg_s2{};  // for the feed hold's deceleration; <= 0: stops at once
  Joints start_deg{};         // where the arm physically is at power-on (the arm file's home)
  // true: the machine position starts at start_deg, soft limits on (an arm already homed);
  // false: it starts at 0 on every axis, as a real controller's does, soft limits off.
  bool power_on_homed = true;
  // Homing switches ($22=1): starts in Alarm until $H (or $X); $H moves to start_deg and sets
  // the machine position there, soft limits on.
  bool homing_switches = false;
  double homing_rate_deg_min = 500;      // $25
  double junction_deviation_deg = 0.01;  // $11
};

/// One executed motion block, reported when it completes.
using MoveListener = std::function<void(long line, const Joints& end_deg, double duration_s)>;

class Controller {
 public:
  using Clock = std::chrono::steady_clock;

  Controller(ControllerConfig config, MoveListener on_move);

  /// A client connected: the banner (and the unlock hint in Alarm).
  void connect();
  /// The client went away: its unread input and unsent output are gone; motion goes on.
  void disconnect();
  /// One byte off the wire.
  void receive(unsigned char byte);
  /// Moves simulated time up to now and runs the protocol loop as far as it can.
  void service();
  /// Moves simulated time up to now (motion only: a stalled controller still moves).
  void advanceToNow();

  /// Wall time until something the protocol waits for happens (a block ends, a dwell ends);
  /// nullopt when nothing is due.
  std::optional<Clock::duration> untilNextEvent() const;

  std::string& output() { return output_; }
  /// The machine position (MPos) now.
  Joints position_deg() const;
  /// Where the joints physically are now: MPos plus the power-on origin (the same once homed).
  Joints true_position_deg() const;
  void injectError(long line, int code) { injected_errors_[line] = code; }
  /// Tests: answer error:code to the first line that reads `cleaned` (as the line assembler
  /// leaves it: upper case, no spaces); injectedAt() is then its number, else -1.
  void injectErrorOn(const std::string& cleaned, int code) { injected_texts_[cleaned] = code; }
  long injectedAt() const { return injected_at_; }

  /// How many axes it drives (grbl 3; grblHAL the arm's joints).
  int axes() const { return config_.axes; }

 private:
  enum class Hold { kNone, kDecelerating, kHeld };
  /// A planner block. Its duration follows GRBL's velocity profile: entry and exit speeds
  /// planned over the queue (replan), accelerating and decelerating at the block's
  /// acceleration, cruising at its nominal speed.
  struct Block {
    Joints target_deg;
    double duration_s = 0;
    long line = 0;
    bool jog = false;
    bool homing = false;
    double length_deg = 0;       // along the X Y Z A vector
    Joints unit{};               // its direction
    double nominal_deg_s = 0;    // cruise speed (F, or 60/F for G93, clamped by $11x)
    double accel_deg_s2 = 0;     // the fastest every axis allows ($12x); infinite: none
    double max_entry_deg_s = 0;  // at the junction with the block before
    double entry_deg_s = 0;      // planned
  };
  struct PendingLine {
    enum class Stage { kSync, kDwell, kPlan, kFlow, kHoming };
    long number = 0;
    ParsedLine parsed;
    Stage stage = Stage::kPlan;
    double dwell_left_s = 0;
    bool jog = false;
  };

  // The serial side.
  void handleRealtime(unsigned char byte);
  bool pushRx(char byte);
  bool takeLine(std::string& line, bool& overflow);
  bool runProtocol();
  void handleLine(const std::string& line, bool overflow);
  void handleGcode(long number, const std::string& line);
  bool advancePending();
  void reply(int error);
  void emit(const std::string& line);

  // $ commands.
  int systemCommand(const std::string& line);
  int writeSetting(const std::string& command);
  void startHoming(long number);
  void finishHoming();
  void startJog(long number, const std::string& words);
  void reportBuildInfo();
  void reportSettings();
  void reportModes();
  void reportParameters();
  void reportStatus();

  // Motion.
  void advance(double dt_s);
  void advanceMotion(double dt_s);
  void advanceBlocks(double block_time_s);
  void completeFrontBlock();
  void plan(const Joints& target_deg, double nominal_duration_s, long line, bool jog,
            bool homing = false);
  void replan();
  double junctionSpeed(const Block& before, const Block& after) const;
  double blockDuration(const Joints& from_deg, const Joints& to_deg, bool rapid, bool inverse_time,
                       double feed) const;
  bool withinLimits(const Joints& target_deg) const;
  bool withinTravel(const Joints& machine_target_deg) const;  // the physical end stops
  bool softLimits() const { return config_.power_on_homed || config_.homing_switches; }
  ParserPosition parserPosition() const { return {parser_position_deg_, g54_deg_, g92_deg_}; }
  Joints workOffset() const { return parserPosition().workOffset(); }
  void stopMotionNow();
  void feedHold();
  void cycleStart();
  void jogCancel();
  void softReset();
  void raiseLimitAlarm(int code);
  void endProgram();
  double speedNow_deg_min() const;
  struct Motion {
    double distance_deg = 0, speed_deg_s = 0;
  };
  /// Where the front block's profile is after `elapsed_s` of it: distance along it, speed.
  Motion frontMotionAt(double elapsed_s) const;
  double decelerationTime_s() const;

  bool moving() const { return !planner_.empty() && hold_ != Hold::kHeld; }
  bool jogging() const { return !planner_.empty() && planner_.front().jog; }
  bool idle() const { return !alarm_ && planner_.empty() && hold_ == Hold::kNone; }
  bool homing() const { return pending_ && pending_->stage == PendingLine::Stage::kHoming; }
  bool outputFull() const;
  int rxCapacity() const { return config_.rx_buffer_bytes - 1; }
  Dialect dialect() const { return {config_.flavor, config_.axes}; }
  std::string banner() const;
  std::string stateName() const;
  std::string formatJoints(const Joints& joints_deg) const;

  ControllerConfig config_;
  MoveListener on_move_;
  Clock::time_point last_advance_;

  // Receive side.
  std::deque<char> rx_;
  std::string line_;
  bool line_overflow_ = false, in_parentheses_ = false, in_semicolon_ = false;
  bool last_was_cr_ = false;
  bool discard_output_ = true;  // no client: responses go nowhere
  long lines_taken_ = 0;        // since start or soft reset
  std::map<long, int> injected_errors_;
  std::map<std::string, int> injected_texts_;
  long injected_at_ = -1;
  std::optional<PendingLine> pending_;

  // Machine.
  bool alarm_ = false;
  bool needs_reset_ = false;  // a critical alarm (soft limit): nothing but a reset helps
  Hold hold_ = Hold::kNone;
  double decel_total_s_ = 0, decel_elapsed_s_ = 0;
  std::deque<Block> planner_;
  double block_elapsed_s_ = 0;
  Joints block_start_deg_{};  // where the front block began; the position when idle
  ModalState modal_;
  Joints parser_position_deg_{};  // machine coordinates
  Joints origin_deg_{};           // true position = machine position + origin
  Joints g54_deg_{}, g92_deg_{};  // work offsets: kept over soft resets
  int status_mask_ = 0;           // $10: bit 0 MPos (else WPos)
  int wco_countdown_ = 0;         // status reports until WCO is reported again

  std::string output_;
};

}  // namespace shufa::armsim
