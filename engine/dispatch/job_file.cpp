// Job files for people with their own sender: the same lines, written whole or not at all.
#include "dispatch/dispatch.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace shufa::dispatch {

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
