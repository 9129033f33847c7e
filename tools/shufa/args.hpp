// Small argument helpers shared by the shufa subcommands.
#pragma once

#include <charconv>
#include <optional>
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

}  // namespace shufa::cli
