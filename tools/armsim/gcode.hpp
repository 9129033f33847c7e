// The G-code subset of shufa-armsim, parsed the way GRBL 1.1's gc_execute_line checks a block:
// words first (errors 1, 2, 20, 21, 23, 25, 4), then the block against the modal state (22, 26,
// 27, 28, 31, 36). Lines arrive cleaned by the line assembler: upper case, no spaces, no
// comments. Joint values are degrees throughout (the arm's X Y Z A = joints 1-4).
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace shufa::armsim {

/// The most axes a controller drives (grblHAL's X Y Z A B C); Joints beyond a controller's
/// own axes stay 0.
constexpr int kAxes = 6;
using Joints = std::array<double, kAxes>;

enum class Flavor { kGrbl, kGrblHal };

/// What the parser accepts: grbl 1.1 drives X Y Z; grblHAL X Y Z and, by its build, A, B, C.
struct Dialect {
  Flavor flavor = Flavor::kGrblHal;
  int axes = 4;
};

// GRBL 1.1 status codes the simulator answers (error:N).
namespace status {
constexpr int kOk = 0;
constexpr int kExpectedCommandLetter = 1;
constexpr int kBadNumberFormat = 2;
constexpr int kInvalidStatement = 3;
constexpr int kNegativeValue = 4;
constexpr int kSettingDisabled = 5;  // $H: homing is not enabled
constexpr int kIdleError = 8;
constexpr int kSystemGcLock = 9;
constexpr int kOverflow = 11;
constexpr int kSoftLimitsNeedHoming = 10;
constexpr int kTravelExceeded = 15;
constexpr int kInvalidJogCommand = 16;
constexpr int kUnsupportedCommand = 20;
constexpr int kModalGroupViolation = 21;
constexpr int kUndefinedFeedRate = 22;
constexpr int kCommandValueNotInteger = 23;
constexpr int kWordRepeated = 25;
constexpr int kNoAxisWords = 26;
constexpr int kInvalidLineNumber = 27;
constexpr int kValueWordMissing = 28;
constexpr int kAxisWordsExist = 31;
constexpr int kUnusedWords = 36;
}  // namespace status

enum class MotionMode { kRapid, kLinear, kNone };
enum class ProgramFlow { kNone, kPause, kEnd };

/// The parser's modal state that matters here (GRBL's gc_state.modal and feed rate).
struct ModalState {
  MotionMode motion = MotionMode::kRapid;  // GRBL's power-up default is G0
  bool relative = false;                   // G91
  bool inverse_time = false;               // G93
  double feed = 0;                         // F, degrees per minute in G94; 0 = undefined
};

/// What one accepted G-code line asks for, in execution order: dwell, motion, program flow.
struct ParsedLine {
  ModalState modal;  // the modal state after the line
  std::optional<double> dwell_s;
  std::optional<Joints> target_deg;  // absolute end of the motion
  bool rapid = false;
  double feed = 0;  // the block's F: degrees per minute (G94) or 1/minutes (G93)
  bool inverse_time = false;
  ProgramFlow flow = ProgramFlow::kNone;
  // Work offsets the line sets (G10 L2/L20 P0/P1 for G54, G92, G92.1), in degrees.
  std::optional<Joints> set_g54_deg, set_g92_deg;
};

/// Where the parser stands: its machine position (the end of the last planned motion) and
/// the work offsets, so that work coordinates = machine - g54 - g92.
struct ParserPosition {
  Joints machine_deg{};
  Joints g54_deg{}, g92_deg{};
  Joints workOffset() const {
    Joints offset{};
    for (int axis = 0; axis < kAxes; ++axis) offset[axis] = g54_deg[axis] + g92_deg[axis];
    return offset;
  }
};

struct ParseOutcome {
  int error = status::kOk;
  ParsedLine line;
};

/// A G-code block against the modal state and the parser position. Axis words are work
/// coordinates (G53: machine coordinates); the target comes out in machine coordinates.
ParseOutcome parseGcode(std::string_view line, const Dialect& dialect, const ModalState& modal,
                        const ParserPosition& position);

/// A jog: the words after `$J=` (G21 G90/G91 G53, axis words, F in degrees per minute
/// required; nothing else). Without G90/G91 the parser's distance mode applies; the jog
/// changes no modal state. The target comes out in machine coordinates.
struct JogOutcome {
  int error = status::kOk;
  Joints target_deg{};
  double feed_deg_min = 0;
};
JogOutcome parseJog(std::string_view words, const Dialect& dialect, const ModalState& modal,
                    const ParserPosition& position);

}  // namespace shufa::armsim
