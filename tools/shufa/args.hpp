// Small argument helpers shared by the shufa subcommands.
#pragma once

#include <charconv>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace shufa::cli {

/// A whole number >= 1 written in full ("12", not "12x", "+12" or " 12"); nothing otherwise.
inline std::optional<int> parsePositiveInt(std::string_view text) {
  int value = 0;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (result.ec != std::errc() || result.ptr != end || value <= 0) return std::nullopt;
  return value;
}

/// The value of a whole-number option; std::invalid_argument naming the option otherwise.
inline int requirePositiveInt(const std::string& option, const std::string& text) {
  const std::optional<int> value = parsePositiveInt(text);
  if (!value) {
    throw std::invalid_argument(option + " needs a positive whole number, got '" + text + "'");
  }
  return *value;
}

/// Training and tuning read Jun Da ranks 1-3,500 only: rarer characters are kept for
/// independent evaluation. std::invalid_argument for a larger --top.
inline void requireTuningTop(int top_n) {
  if (top_n > 3500) {
    throw std::invalid_argument("--top at most 3500: rarer characters are for evaluation only");
  }
}

/// The value of a number option: finite, above 0, written in full ("1.5", not "1.5x").
inline double requirePositiveNumber(const std::string& option, const std::string& text) {
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(value > 0) || !std::isfinite(value)) {
    throw std::invalid_argument(option + " needs a positive number, got '" + text + "'");
  }
  return value;
}

}  // namespace shufa::cli
