// Where shufa finds the files it ships (models, styles, arms, the web UI, the corpus data),
// with one search order for all of them and no source path compiled in.
#pragma once

#include <filesystem>
#include <vector>

namespace shufa::core {

/// The places `relative` (such as "assets/arms") is looked for, in order: the environment
/// variable `env` when it is set and not empty (the file or folder itself); share/shufa/ in
/// the running executable's folder or one of its three parents (an installed tree's
/// bin/../share/shufa, the build tree's build/share/shufa); the install prefix's share/shufa.
std::vector<std::filesystem::path> resourceCandidates(const char* env,
                                                      const std::filesystem::path& relative);

/// The first candidate that exists; when none does, the last, so that an error names where
/// the file was expected. A flag's value, when a caller has one, goes before all of these.
std::filesystem::path resourcePath(const char* env, const std::filesystem::path& relative);

}  // namespace shufa::core
