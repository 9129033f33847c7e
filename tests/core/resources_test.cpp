// Shipped files are found beside the executable (the build tree's share/shufa here), unless
// the environment names them; nothing falls back to a source path.
#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>

#include "core/resources.hpp"

namespace shufa::core {
namespace {

namespace fs = std::filesystem;

/// Sets an environment variable for one scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(Resources, FoundInTheShareFolderBesideTheExecutable) {
  ScopedEnv unset("SHUFA_TEST_RESOURCE", "");
  const fs::path arms = resourcePath("SHUFA_TEST_RESOURCE", "assets/arms");
  ASSERT_TRUE(fs::is_directory(arms)) << arms;
  EXPECT_TRUE(fs::equivalent(arms, fs::path(SHUFA_SOURCE_DIR) / "assets" / "arms")) << arms;
  EXPECT_EQ(arms.parent_path().parent_path().filename(), "shufa") << arms;
  EXPECT_EQ(arms.parent_path().parent_path().parent_path().filename(), "share") << arms;
}

TEST(Resources, TheEnvironmentWinsEvenWhenItNamesNothing) {
  ScopedEnv set("SHUFA_TEST_RESOURCE", "/nonexistent/arms");
  EXPECT_EQ(resourcePath("SHUFA_TEST_RESOURCE", "assets/arms"), "/nonexistent/arms");
  EXPECT_EQ(resourceCandidates("SHUFA_TEST_RESOURCE", "assets/arms").front(), "/nonexistent/arms");
}

TEST(Resources, MissingEverywhereNamesTheInstallPrefix) {
  ScopedEnv unset("SHUFA_TEST_RESOURCE", "");
  const auto candidates = resourceCandidates("SHUFA_TEST_RESOURCE", "no/such/file");
  ASSERT_GE(candidates.size(), 2u);
  const fs::path found = resourcePath("SHUFA_TEST_RESOURCE", "no/such/file");
  EXPECT_EQ(found, candidates.back());
  EXPECT_EQ(found.filename(), "file");
  const std::string source_tree = (fs::path(SHUFA_SOURCE_DIR) / "no").string();
  for (const auto& candidate : candidates) {
    EXPECT_EQ(candidate.string().rfind(source_tree, 0), std::string::npos) << candidate;
    EXPECT_NE(candidate.string().find("share/shufa/no/such/file"), std::string::npos) << candidate;
  }
}

}  // namespace
}  // namespace shufa::core
