#include "gcode.hpp"

#include <charconv>
#include <cmath>
#include <string>
#include <vector>

namespace shufa::armsim {
namespace {

// GRBL's modal groups: two commands of one group in a block is error 21.
enum Group : unsigned {
  kGroupMotion = 1u << 0,
  kGroupNonModal = 1u << 1,
  kGroupPlane = 1u << 2,
  kGroupDistance = 1u << 3,
  kGroupFeedMode = 1u << 4,
  kGroupUnits = 1u << 5,
  kGroupCutterCompensation = 1u << 6,
  kGroupToolLength = 1u << 7,
  kGroupCoordinates = 1u << 8,
  kGroupPathControl = 1u << 9,
  kGroupStop = 1u << 10,
  kGroupSpindle = 1u << 11,
  kGroupCoolant = 1u << 12,
};

constexpr double kMaxLineNumber = 9999999;  // GRBL's MAX_LINE_NUMBER

struct Word {
  char letter;
  double value;
};

/// The words of one block, before the modal state is applied.
struct BlockWords {
  unsigned groups = 0;
  unsigned letters_seen = 0;  // value words, one bit per letter (error 25 on a repeat)
  std::optional<MotionMode> motion;
  bool dwell = false;
  bool machine_coords = false;              // G53
  bool set_coordinates = false;             // G10
  bool set_g92 = false, reset_g92 = false;  // G92, G92.1
  std::optional<bool> relative, inverse_time;
  ProgramFlow flow = ProgramFlow::kNone;
  std::optional<double> f, n, p, l;
  std::array<std::optional<double>, kAxes> axes;
  bool unused_words = false;   // words GRBL knows but no command here uses (error 36)
  bool jog_forbidden = false;  // anything a $J= line may not hold
  bool has_axes() const {
    for (const auto& axis : axes)
      if (axis) return true;
    return false;
  }
};

/// GRBL's read_float: an optional sign, digits with at most one point, no exponent.
bool readNumber(std::string_view line, size_t& pos, double& value) {
  const size_t start = pos;
  if (pos < line.size() && (line[pos] == '-' || line[pos] == '+')) ++pos;
  int digits = 0;
  bool point = false;
  for (; pos < line.size(); ++pos) {
    const char c = line[pos];
    if (c >= '0' && c <= '9') {
      ++digits;
    } else if (c == '.' && !point) {
      point = true;
    } else {
      break;
    }
  }
  if (digits == 0) return false;
  // from_chars takes no '+'; the scanned text is digits and one point, so it cannot fail.
  const size_t number_start = line[start] == '+' ? start + 1 : start;
  std::from_chars(line.data() + number_start, line.data() + pos, value);
  return true;
}

int readWords(std::string_view line, std::vector<Word>& words) {
  size_t pos = 0;
  while (pos < line.size()) {
    const char letter = line[pos++];
    if (letter < 'A' || letter > 'Z') return status::kExpectedCommandLetter;
    double value = 0;
    if (!readNumber(line, pos, value)) return status::kBadNumberFormat;
    words.push_back({letter, value});
  }
  return status::kOk;
}

int claimGroup(BlockWords& block, unsigned group) {
  if (block.groups & group) return status::kModalGroupViolation;
  block.groups |= group;
  return status::kOk;
}

bool isInteger(double value) { return std::abs(value - std::round(value)) < 1e-6; }

// Codes beyond any GRBL knows are unsupported; the bound also keeps lround defined.
constexpr double kLargestCode = 1000;

int applyGCommand(double value, BlockWords& block) {
  if (std::abs(value) > kLargestCode) return status::kUnsupportedCommand;
  const long code = std::lround(std::trunc(value));
  auto claim = [&](unsigned group) {
    if (!isInteger(value)) return status::kCommandValueNotInteger;
    return claimGroup(block, group);
  };
  if (std::abs(value - 92.1) < 1e-6) {
    block.reset_g92 = true;
    block.jog_forbidden = true;
    return claimGroup(block, kGroupNonModal);
  }
  int error = status::kOk;
  switch (code) {
    case 0:
    case 1:
    case 80:
      error = claim(kGroupMotion);
      block.motion =
          code == 0 ? MotionMode::kRapid : (code == 1 ? MotionMode::kLinear : MotionMode::kNone);
      block.jog_forbidden = true;
      break;
    case 4:
      error = claim(kGroupNonModal);
      block.dwell = true;
      block.jog_forbidden = true;
      break;
    case 53:
      error = claim(kGroupNonModal);
      block.machine_coords = true;
      break;
    case 10:
      error = claim(kGroupNonModal);
      block.set_coordinates = true;
      block.jog_forbidden = true;
      break;
    case 92:
      error = claim(kGroupNonModal);
      block.set_g92 = true;
      block.jog_forbidden = true;
      break;
    case 17:  // planes only matter for arcs, which are not modelled
    case 18:
    case 19:
      error = claim(kGroupPlane);
      block.jog_forbidden = true;
      break;
    case 21:
      error = claim(kGroupUnits);
      break;
    case 90:
    case 91:
      error = claim(kGroupDistance);
      block.relative = code == 91;
      break;
    case 93:
    case 94:
      error = claim(kGroupFeedMode);
      block.inverse_time = code == 93;
      block.jog_forbidden = true;
      break;
    case 40:
      error = claim(kGroupCutterCompensation);
      block.jog_forbidden = true;
      break;
    case 49:
      error = claim(kGroupToolLength);
      block.jog_forbidden = true;
      break;
    case 54:
      error = claim(kGroupCoordinates);
      block.jog_forbidden = true;
      break;
    case 61:
      error = claim(kGroupPathControl);
      block.jog_forbidden = true;
      break;
    default:  // G20 too: the arm's unit is the degree, inches make no sense for it
      return status::kUnsupportedCommand;
  }
  return error;
}

int applyMCommand(double value, BlockWords& block) {
  if (std::abs(value) > kLargestCode) return status::kUnsupportedCommand;
  const long code = std::lround(std::trunc(value));
  unsigned group = 0;
  switch (code) {
    case 0:
      block.flow = ProgramFlow::kPause;
      group = kGroupStop;
      break;
    case 1:  // optional stop: GRBL ignores it
      group = kGroupStop;
      break;
    case 2:
    case 30:
      block.flow = ProgramFlow::kEnd;
      group = kGroupStop;
      break;
    case 3:  // spindle and coolant have nothing to drive on the arm: accepted, no effect
    case 4:
    case 5:
      group = kGroupSpindle;
      break;
    case 7:
    case 8:
    case 9:
      group = kGroupCoolant;
      break;
    default:
      return status::kUnsupportedCommand;
  }
  if (!isInteger(value)) return status::kCommandValueNotInteger;
  block.jog_forbidden = true;
  return claimGroup(block, group);
}

int axisIndex(char letter, const Dialect& dialect) {
  constexpr std::string_view kLetters = "XYZABC";
  const size_t at = kLetters.find(letter);
  return at != std::string_view::npos && static_cast<int>(at) < dialect.axes ? static_cast<int>(at)
                                                                             : -1;
}

bool isArcOrCycleWord(char letter) {
  return letter == 'I' || letter == 'J' || letter == 'K' || letter == 'R';
}

int applyValueWord(const Word& word, const Dialect& dialect, BlockWords& block) {
  const unsigned bit = 1u << (word.letter - 'A');
  if (block.letters_seen & bit) return status::kWordRepeated;
  block.letters_seen |= bit;
  const char letter = word.letter;
  const bool sign_matters =
      letter == 'F' || letter == 'N' || letter == 'P' || letter == 'S' || letter == 'T';
  if (sign_matters && word.value < 0) return status::kNegativeValue;
  if (const int axis = axisIndex(letter, dialect); axis >= 0) {
    block.axes[axis] = word.value;
  } else if (letter == 'F') {
    block.f = word.value;
  } else if (letter == 'N') {
    block.n = word.value;
  } else if (letter == 'P') {
    block.p = word.value;
    block.jog_forbidden = true;
  } else if (letter == 'L') {
    block.l = word.value;
    block.jog_forbidden = true;
  } else if (letter == 'S' || letter == 'T') {  // spindle speed, tool: accepted, no effect
    block.jog_forbidden = true;
  } else if (dialect.flavor == Flavor::kGrblHal || isArcOrCycleWord(letter)) {
    // grblHAL knows every letter as a word and reports the unused ones (the transcript's
    // `G1 B10` -> error:36); grbl 1.1 knows only its own words.
    block.unused_words = true;
    block.jog_forbidden = true;
  } else {
    return status::kUnsupportedCommand;
  }
  return status::kOk;
}

int readBlock(std::string_view line, const Dialect& dialect, BlockWords& block) {
  std::vector<Word> words;
  if (const int error = readWords(line, words)) return error;
  for (const Word& word : words) {
    int error = status::kOk;
    if (word.letter == 'G') {
      error = applyGCommand(word.value, block);
    } else if (word.letter == 'M') {
      error = applyMCommand(word.value, block);
    } else {
      error = applyValueWord(word, dialect, block);
    }
    if (error) return error;
  }
  if (block.n && (*block.n > kMaxLineNumber || !isInteger(*block.n)))
    return status::kInvalidLineNumber;
  return status::kOk;
}

/// The machine target of the block's axis words: work coordinates shifted by the work
/// offset, or machine coordinates under G53 (absolute, as GRBL has it).
Joints targetOf(const BlockWords& block, bool relative, const ParserPosition& position) {
  Joints target = position.machine_deg;
  const Joints offset = block.machine_coords ? Joints{} : position.workOffset();
  for (int axis = 0; axis < kAxes; ++axis) {
    if (!block.axes[axis]) continue;
    target[axis] = relative && !block.machine_coords
                       ? position.machine_deg[axis] + *block.axes[axis]
                       : *block.axes[axis] + offset[axis];
  }
  return target;
}

/// G10 L2/L20 P0/P1 (G54, the one coordinate system modelled) and G92: the new offsets.
int coordinateChange(const BlockWords& block, const ParserPosition& position, ParsedLine& parsed) {
  if (block.set_coordinates) {
    if (!block.l || !block.p) return status::kValueWordMissing;
    if (*block.l != 2 && *block.l != 20) return status::kUnsupportedCommand;
    if (*block.p != 0 && *block.p != 1) return status::kUnsupportedCommand;
    if (!block.has_axes()) return status::kNoAxisWords;
    Joints g54 = position.g54_deg;
    for (int axis = 0; axis < kAxes; ++axis) {
      if (!block.axes[axis]) continue;
      g54[axis] = *block.l == 2
                      ? *block.axes[axis]
                      : position.machine_deg[axis] - position.g92_deg[axis] - *block.axes[axis];
    }
    parsed.set_g54_deg = g54;
  } else if (block.set_g92) {
    if (!block.has_axes()) return status::kNoAxisWords;
    Joints g92 = position.g92_deg;
    for (int axis = 0; axis < kAxes; ++axis)
      if (block.axes[axis])
        g92[axis] = position.machine_deg[axis] - position.g54_deg[axis] - *block.axes[axis];
    parsed.set_g92_deg = g92;
  } else if (block.reset_g92) {
    if (block.has_axes()) return status::kAxisWordsExist;
    parsed.set_g92_deg = Joints{};
  }
  return status::kOk;
}

ModalState nextModalState(const BlockWords& block, const ModalState& modal) {
  ModalState next = modal;
  if (block.inverse_time) next.inverse_time = *block.inverse_time;
  // GRBL: switching from G93 back to G94 leaves the feed rate undefined until an F word.
  if (modal.inverse_time && !next.inverse_time) next.feed = 0;
  if (block.relative) next.relative = *block.relative;
  if (block.motion) next.motion = *block.motion;
  if (block.f) next.feed = *block.f;
  return next;
}

}  // namespace

ParseOutcome parseGcode(std::string_view line, const Dialect& dialect, const ModalState& modal,
                        const ParserPosition& position) {
  ParseOutcome outcome;
  BlockWords block;
  if ((outcome.error = readBlock(line, dialect, block))) return outcome;
  ParsedLine& parsed = outcome.line;
  parsed.modal = nextModalState(block, modal);
  if (block.set_coordinates || block.set_g92 || block.reset_g92) {
    // Their axis words are offsets, not a motion (GRBL's axis-command group).
    if (block.unused_words || (block.p && !block.set_coordinates))
      outcome.error = status::kUnusedWords;
    if (!outcome.error) outcome.error = coordinateChange(block, position, parsed);
    if (!outcome.error) parsed.flow = block.flow;
    return outcome;
  }
  if (block.l) {
    outcome.error = status::kUnusedWords;
    return outcome;
  }
  const bool moves = block.has_axes() && parsed.modal.motion != MotionMode::kNone;
  parsed.inverse_time = parsed.modal.inverse_time;
  // In G93 every feed move needs its own F; in G94 the modal F must be defined.
  parsed.feed = parsed.inverse_time ? block.f.value_or(0) : parsed.modal.feed;
  if (moves && parsed.modal.motion == MotionMode::kLinear && parsed.feed <= 0)
    outcome.error = status::kUndefinedFeedRate;
  else if (block.dwell && !block.p)
    outcome.error = status::kValueWordMissing;
  else if (block.has_axes() && parsed.modal.motion == MotionMode::kNone)
    outcome.error = status::kAxisWordsExist;
  else if (block.unused_words || (block.p && !block.dwell))
    outcome.error = status::kUnusedWords;
  if (outcome.error) return outcome;
  if (block.dwell) parsed.dwell_s = *block.p;
  if (moves) {
    parsed.target_deg = targetOf(block, parsed.modal.relative, position);
    parsed.rapid = parsed.modal.motion == MotionMode::kRapid;
  }
  parsed.flow = block.flow;
  return outcome;
}

JogOutcome parseJog(std::string_view words, const Dialect& dialect, const ModalState& modal,
                    const ParserPosition& position) {
  JogOutcome outcome;
  BlockWords block;
  if ((outcome.error = readBlock(words, dialect, block))) return outcome;
  if (block.jog_forbidden || block.flow != ProgramFlow::kNone)
    outcome.error = status::kInvalidJogCommand;
  else if (!block.f || *block.f <= 0)
    outcome.error = status::kUndefinedFeedRate;
  else if (!block.has_axes())
    outcome.error = status::kNoAxisWords;
  if (outcome.error) return outcome;
  outcome.target_deg = targetOf(block, block.relative.value_or(modal.relative), position);
  outcome.feed_deg_min = *block.f;
  return outcome;
}

}  // namespace shufa::armsim
