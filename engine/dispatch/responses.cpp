// Parsing what a GRBL 1.1 controller sends. Every function here is total: it takes any bytes,
// never throws, and does work bounded by the line's length (number lists are capped).
#include "dispatch/dispatch.hpp"

#include <array>
#include <charconv>
#include <cmath>

namespace shufa::dispatch {
namespace {

// grblHAL has up to 6 axes (ABC); no report needs more than this many values.
constexpr std::size_t kMaxValues = 9;

std::string_view trimRight(std::string_view text) {
  while (!text.empty() &&
         (text.back() == '\r' || text.back() == '\n' || text.back() == ' ' || text.back() == '\t'))
    text.remove_suffix(1);
  return text;
}

bool startsWith(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

std::optional<long> parseInteger(std::string_view text) {
  long value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || text.empty()) return {};
  return value;
}

std::optional<int> parseInt(std::string_view text) {
  const auto value = parseInteger(text);
  if (!value || *value < -1'000'000'000 || *value > 1'000'000'000) return {};
  return static_cast<int>(*value);
}

std::optional<double> parseNumber(std::string_view text) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);  // from_chars refuses '+'
  double value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || text.empty() ||
      !std::isfinite(value))
    return {};
  return value;
}

// Splits on `separator`, at most kMaxValues + 1 pieces (the last keeps the rest).
std::vector<std::string_view> split(std::string_view text, char separator) {
  std::vector<std::string_view> pieces;
  while (pieces.size() < kMaxValues) {
    const std::size_t at = text.find(separator);
    if (at == std::string_view::npos) break;
    pieces.push_back(text.substr(0, at));
    text.remove_prefix(at + 1);
  }
  pieces.push_back(text);
  return pieces;
}

// A comma list of numbers; empty when any is malformed or there are too many.
std::vector<double> parseNumbers(std::string_view text) {
  const auto pieces = split(text, ',');
  if (pieces.size() > kMaxValues) return {};
  std::vector<double> values;
  for (const auto piece : pieces) {
    const auto value = parseNumber(piece);
    if (!value) return {};
    values.push_back(*value);
  }
  return values;
}

struct StateName {
  std::string_view name;
  MachineState state;
};
constexpr std::array<StateName, 9> kStates = {{{"Idle", MachineState::Idle},
                                               {"Run", MachineState::Run},
                                               {"Hold", MachineState::Hold},
                                               {"Jog", MachineState::Jog},
                                               {"Alarm", MachineState::Alarm},
                                               {"Door", MachineState::Door},
                                               {"Check", MachineState::Check},
                                               {"Home", MachineState::Home},
                                               {"Sleep", MachineState::Sleep}}};

// `Hold:0` -> Hold, 0; `Run` -> Run, -1.
bool parseState(std::string_view field, StatusReport& report) {
  const std::size_t colon = field.find(':');
  const std::string_view name = field.substr(0, colon);
  for (const auto& known : kStates) {
    if (known.name != name) continue;
    report.state = known.state;
    if (colon != std::string_view::npos)
      report.substate = parseInt(field.substr(colon + 1)).value_or(-1);
    return true;
  }
  return false;
}

void parseField(std::string_view field, StatusReport& report) {
  const std::size_t colon = field.find(':');
  if (colon == std::string_view::npos) return;
  const std::string_view key = field.substr(0, colon);
  const std::string_view value = field.substr(colon + 1);
  if (key == "MPos") {
    report.machine_pos = parseNumbers(value);
  } else if (key == "WPos") {
    report.work_pos = parseNumbers(value);
  } else if (key == "WCO") {
    report.work_offset = parseNumbers(value);
  } else if (key == "Bf") {
    const auto pieces = split(value, ',');
    if (pieces.size() != 2) return;
    report.planner_blocks_free = parseInt(pieces[0]);
    report.rx_bytes_free = parseInt(pieces[1]);
  } else if (key == "FS" || key == "F") {
    const auto values = parseNumbers(value);
    if (values.size() >= 1) report.feed = values[0];
    if (values.size() >= 2) report.spindle = values[1];
  } else if (key == "Ln") {
    report.line_number = parseInteger(value);
  }
}

// `[KEY:rest]` -> rest, when the line is that message.
std::optional<std::string_view> messageBody(std::string_view line, std::string_view key) {
  line = trimRight(line);
  if (line.size() < key.size() + 3 || line.front() != '[' || line.back() != ']') return {};
  line = line.substr(1, line.size() - 2);
  if (!startsWith(line, key) || line[key.size()] != ':') return {};
  return line.substr(key.size() + 1);
}

void parseOptions(std::string_view body, BuildInfo& info) {
  const auto fields = split(body, ',');
  info.option_codes = std::string(fields[0]);
  if (fields.size() > 1) info.planner_blocks = parseInt(fields[1]);
  if (fields.size() > 2) info.rx_buffer_bytes = parseInt(fields[2]);
  // grblHAL's fourth field is the axis count; AXS, when present, says the same.
  if (fields.size() > 3 && !info.axis_count) info.axis_count = parseInt(fields[3]);
}

void parseAxes(std::string_view body, BuildInfo& info) {
  const auto fields = split(body, ':');
  if (fields.size() != 2) return;
  info.axis_count = parseInt(fields[0]);
  if (fields[1].size() <= kMaxValues) info.axis_letters = std::string(fields[1]);
}

// The GRBL 1.1 tables (gnea/grbl doc/csv), in a few words each.
constexpr std::array<std::string_view, 39> kErrors = {
    "",
    "expected command letter",
    "bad number format",
    "invalid $ statement",
    "negative value",
    "homing not enabled",
    "step pulse under 3 us",
    "EEPROM read failed, defaults restored",
    "$ command needs Idle",
    "G-code locked during alarm or jog",
    "soft limits need homing enabled",
    "line overflow (too many characters)",
    "step rate over 30 kHz",
    "safety door open",
    "line too long for EEPROM",
    "jog target beyond machine travel",
    "invalid jog command",
    "laser mode needs PWM output",
    "unknown error 18",
    "unknown error 19",
    "unsupported or invalid G-code command",
    "modal group violation",
    "undefined feed rate",
    "command needs an integer value",
    "more than one command needing axis words",
    "repeated G-code word",
    "no axis words for a command that needs them",
    "invalid line number",
    "missing a required value word",
    "G59.x work coordinates not supported",
    "G53 only with G0 and G1",
    "axis words with no command that uses them",
    "G2/G3 arc needs an in-plane axis word",
    "invalid motion target",
    "invalid arc radius",
    "G2/G3 arc needs an in-plane offset word",
    "unused value words in block",
    "G43.1 offset not on the tool length axis",
    "tool number over the maximum",
};

constexpr std::array<std::string_view, 11> kAlarms = {
    "",
    "hard limit: position likely lost, re-home",
    "soft limit: target beyond machine travel, position kept",
    "reset while in motion: position likely lost, re-home",
    "probe fail: probe not in its expected initial state",
    "probe fail: no contact within travel",
    "homing fail: homing cycle reset",
    "homing fail: safety door opened",
    "homing fail: pull-off did not clear the limit switch",
    "homing fail: limit switch not found",
    "homing fail: second dual-axis switch not found",
};

}  // namespace

Response classifyResponse(std::string_view line) {
  Response response;
  line = trimRight(line);
  response.text = std::string(line);
  auto code = [&](std::size_t prefix) { return parseInt(line.substr(prefix)).value_or(0); };
  if (line == "ok") {
    response.kind = ResponseKind::Ok;
  } else if (startsWith(line, "error:")) {
    response.kind = ResponseKind::Error;
    response.code = code(6);
  } else if (startsWith(line, "ALARM:")) {
    response.kind = ResponseKind::Alarm;
    response.code = code(6);
  } else if (line.size() >= 2 && line.front() == '<' && line.back() == '>') {
    response.kind = ResponseKind::Status;
  } else if (line.size() >= 2 && line.front() == '[' && line.back() == ']') {
    response.kind = ResponseKind::Message;
  } else if (startsWith(line, "Grbl ") || startsWith(line, "GrblHAL ")) {
    response.kind = ResponseKind::Banner;
  }
  return response;
}

std::string_view errorMeaning(int code) {
  if (code >= 1 && code < static_cast<int>(kErrors.size())) return kErrors[code];
  return "unknown error code (see the controller's documentation)";
}

std::string_view alarmMeaning(int code) {
  if (code >= 1 && code < static_cast<int>(kAlarms.size())) return kAlarms[code];
  return "unknown alarm code (see the controller's documentation)";
}

std::string describeResponse(const Response& response) {
  switch (response.kind) {
    case ResponseKind::Error:
      return response.text + " (" + std::string(errorMeaning(response.code)) + ")";
    case ResponseKind::Alarm:
      return response.text + " (" + std::string(alarmMeaning(response.code)) + ")";
    default:
      return response.text;
  }
}

std::string_view toString(MachineState state) {
  for (const auto& known : kStates)
    if (known.state == state) return known.name;
  return "Unknown";
}

std::optional<StatusReport> parseStatusReport(std::string_view line) {
  line = trimRight(line);
  if (line.size() < 2 || line.front() != '<' || line.back() != '>') return {};
  line = line.substr(1, line.size() - 2);
  StatusReport report;
  std::size_t field_index = 0;
  while (true) {
    const std::size_t bar = line.find('|');
    const std::string_view field = line.substr(0, bar);
    if (field_index++ == 0) {
      if (!parseState(field, report)) return {};
    } else {
      parseField(field, report);
    }
    if (bar == std::string_view::npos) break;
    line.remove_prefix(bar + 1);
  }
  return report;
}

std::vector<double> machinePosition(const StatusReport& report,
                                    const std::vector<double>& last_offset) {
  if (!report.machine_pos.empty()) return report.machine_pos;
  const std::vector<double>& offset = report.work_offset.empty() ? last_offset : report.work_offset;
  std::vector<double> position = report.work_pos;
  if (offset.size() == position.size())
    for (std::size_t i = 0; i < position.size(); ++i) position[i] += offset[i];
  return position;
}

std::vector<double> workPosition(const StatusReport& report,
                                 const std::vector<double>& last_offset) {
  if (!report.work_pos.empty()) return report.work_pos;
  const std::vector<double>& offset = report.work_offset.empty() ? last_offset : report.work_offset;
  if (report.machine_pos.empty() || offset.size() != report.machine_pos.size()) return {};
  std::vector<double> position = report.machine_pos;
  for (std::size_t i = 0; i < position.size(); ++i) position[i] -= offset[i];
  return position;
}

std::map<std::string, std::vector<double>> parseParameters(const std::vector<std::string>& lines) {
  std::map<std::string, std::vector<double>> parameters;
  for (const auto& line : lines) {
    for (const char* name :
         {"G54", "G55", "G56", "G57", "G58", "G59", "G28", "G30", "G92", "TLO"}) {
      const auto body = messageBody(line, name);
      if (!body) continue;
      // `[PRB:x,y,z:1]` style suffixes do not occur for these; a malformed list is skipped.
      if (auto values = parseNumbers(*body); !values.empty()) parameters[name] = std::move(values);
    }
  }
  return parameters;
}

std::vector<double> workOffsetOf(const std::map<std::string, std::vector<double>>& parameters) {
  const auto g54 = parameters.find("G54"), g92 = parameters.find("G92");
  if (g54 == parameters.end() || g92 == parameters.end() ||
      g54->second.size() != g92->second.size())
    return {};
  std::vector<double> offset = g54->second;
  for (std::size_t i = 0; i < offset.size(); ++i) offset[i] += g92->second[i];
  return offset;
}

std::map<int, double> parseSettings(const std::vector<std::string>& lines) {
  std::map<int, double> settings;
  for (const auto& raw : lines) {
    const std::string_view line = trimRight(raw);
    const auto equals = line.find('=');
    if (line.size() < 4 || line.front() != '$' || equals == std::string_view::npos) continue;
    const auto key = parseInt(line.substr(1, equals - 1));
    // grbl 0.9 follows the value with a comment: `$110=500.000 (x max rate, mm/min)`.
    std::string_view text = line.substr(equals + 1);
    text = text.substr(0, text.find(' '));
    const auto value = parseNumber(text);
    if (key && value && *key >= 0) settings[*key] = *value;
  }
  return settings;
}

BuildInfo parseBuildInfo(const std::vector<std::string>& lines) {
  BuildInfo info;
  for (const auto& line : lines) {
    if (const auto body = messageBody(line, "VER")) {
      std::string_view version = *body;
      // `1.1h.20190830:` — grbl ends the version with a colon and an optional name.
      info.version = std::string(version.substr(0, version.find(':')));
    } else if (const auto body = messageBody(line, "OPT")) {
      parseOptions(*body, info);
    } else if (const auto body = messageBody(line, "AXS")) {
      parseAxes(*body, info);
    } else if (const auto body = messageBody(line, "FIRMWARE")) {
      info.firmware = std::string(*body);
    }
  }
  return info;
}

std::vector<std::string> LineSplitter::feed(std::string_view bytes) {
  std::vector<std::string> lines;
  for (const char byte : bytes) {
    if (byte == '\n') {
      lines.push_back(std::move(partial_));
      partial_.clear();
      overlong_ = false;
    } else if (byte == '\r' || overlong_) {
      continue;
    } else if (partial_.size() >= max_line_bytes_) {
      overlong_ = true;  // keep the head, drop the rest of this line
    } else if (const auto c = static_cast<unsigned char>(byte); c < 0x20 || c >= 0x7f) {
      // GRBL speaks printable ASCII; anything else (a wrong baud rate, line noise) is shown
      // escaped, so that the text stays valid wherever it goes (logs, JSON, the database).
      static constexpr char kHex[] = "0123456789abcdef";
      partial_ += {'\\', 'x', kHex[c >> 4], kHex[c & 15]};
    } else {
      partial_.push_back(byte);
    }
  }
  return lines;
}

}  // namespace shufa::dispatch
