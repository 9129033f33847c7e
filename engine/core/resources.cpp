#include "core/resources.hpp"

#include <cstdlib>
#include <system_error>

#ifndef SHUFA_INSTALL_DATA_DIR
#define SHUFA_INSTALL_DATA_DIR "/usr/local/share/shufa"
#endif

namespace shufa::core {
namespace fs = std::filesystem;
namespace {

constexpr int kParentsSearched = 3;

/// The folder of the running executable; empty where /proc is not mounted.
fs::path executableDir() {
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  return error ? fs::path() : exe.parent_path();
}

}  // namespace

std::vector<fs::path> resourceCandidates(const char* env, const fs::path& relative) {
  std::vector<fs::path> candidates;
  if (const char* given = env ? std::getenv(env) : nullptr; given && *given) {
    candidates.emplace_back(given);
  }
  fs::path dir = executableDir();
  for (int up = 0; up <= kParentsSearched && !dir.empty(); ++up) {
    candidates.push_back(dir / "share" / "shufa" / relative);
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  candidates.push_back(fs::path(SHUFA_INSTALL_DATA_DIR) / relative);
  return candidates;
}

fs::path resourcePath(const char* env, const fs::path& relative) {
  const auto candidates = resourceCandidates(env, relative);
  // A variable that is set is what the user asked for: it wins even when it names nothing,
  // so that the error says so instead of quietly using another file.
  if (const char* given = env ? std::getenv(env) : nullptr; given && *given) {
    return candidates.front();
  }
  std::error_code error;
  for (const auto& candidate : candidates) {
    if (fs::exists(candidate, error)) return candidate;
  }
  return candidates.back();
}

}  // namespace shufa::core
