// Runs the real shufa binary for CLI tests: exit code, stdout and stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace shufa::test {

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout
  std::string error;   // stderr alone
};

/// `environment`: NAME=VALUE words set for this run only.
inline CliRun shufa(const std::string& arguments, const std::string& environment = "") {
  const std::filesystem::path err =
      std::filesystem::temp_directory_path() / ("shufa_cli_err_" + std::to_string(::getpid()));
  const std::string command = (environment.empty() ? "" : "env " + environment + " ") +
                              std::string(SHUFA_BINARY) + " " + arguments + " 2>" + err.string();
  CliRun run;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char buffer[4096];
    while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) run.output.append(buffer, n);
    const int status = ::pclose(pipe);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::ifstream in(err);
  run.error.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  std::filesystem::remove(err);
  return run;
}

}  // namespace shufa::test
