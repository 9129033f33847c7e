// Job files for people with their own sender (the same lines, written whole or not at all),
// and the planned times of a job's lines.
#include "dispatch/dispatch.hpp"

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>

namespace shufa::dispatch {

std::vector<double> plannedLineTimes(const std::vector<std::string>& lines) {
  std::vector<double> times;
  times.reserve(lines.size());
  bool inverse_time = false;
  double total_s = 0;
  for (const std::string& raw : lines) {
    const std::string line = raw.substr(0, raw.find_first_of(";("));
    bool motion = false;
    std::optional<double> feed;
    std::istringstream words(line);
    std::string word;
    while (words >> word) {
      const char letter = static_cast<char>(std::toupper(static_cast<unsigned char>(word[0])));
      char* end = nullptr;
      const double value = std::strtod(word.c_str() + 1, &end);
      if (word.size() < 2 || *end != '\0' || !std::isfinite(value)) continue;
      if (letter == 'G' && (value == 93 || value == 94)) inverse_time = value == 93;
      if (letter == 'G' && (value == 0 || value == 1)) motion = true;
      if (letter == 'F') feed = value;
      if (letter >= 'A' && letter <= 'Z' &&
          std::string_view("XYZABC").find(letter) != std::string_view::npos)
        motion = true;
    }
    if (motion && inverse_time && feed && *feed > 0) total_s += 60 / *feed;
    times.push_back(total_s);
  }
  return times;
}

void writeGcodeFile(const std::vector<std::string>& lines, const std::string& path) {
  namespace fs = std::filesystem;
  // Beside the target, so that the rename stays on one file system and is atomic; the pid
  // keeps two writers of one path from sharing a temporary.
  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out)
      throw DispatchError("cannot write job file " + path + " (creating " + temporary + ")");
    for (const auto& line : lines) {
      if (line.find('\n') != std::string::npos) {
        out.close();
        std::remove(temporary.c_str());
        throw DispatchError("cannot write job file " + path + ": a line holds a newline");
      }
      out << line << '\n';
    }
    out.flush();
    if (!out) {
      out.close();
      std::remove(temporary.c_str());
      throw DispatchError("cannot write job file " + path + ": write failed (disk full?)");
    }
  }
  std::error_code error;
  fs::rename(temporary, path, error);
  if (error) {
    std::remove(temporary.c_str());
    throw DispatchError("cannot write job file " + path + ": " + error.message());
  }
}

}  // namespace shufa::dispatch
