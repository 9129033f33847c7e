// One real shufa-server process (SHUFA_SERVER_BINARY) on an ephemeral port for tests: its
// port read from its "listening on" line, stderr (the access log) appended to a file.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <nlohmann/json.hpp>

#include "server/test_files.hpp"

#include <httplib.h>  // last: its <resolv.h> breaks Eigen (see server/app_impl.hpp)

extern char** environ;

namespace shufa::server::test_support {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// POST /api/characters with the image as the multipart field "image".
inline httplib::Result upload(httplib::Client& client, const std::string& bytes,
                              const httplib::Headers& headers = {}) {
  httplib::MultipartFormDataItems items = {{"image", bytes, "yong.png", "image/png"}};
  return client.Post("/api/characters", headers, items);
}

/// GET path, expecting the status `expected`; the body as JSON (discarded when unparsable).
inline nlohmann::json getJson(httplib::Client& client, const std::string& path,
                              int expected = 200) {
  auto result = client.Get(path.c_str());
  EXPECT_TRUE(result) << path << ": " << httplib::to_string(result.error());
  if (!result) return {};
  EXPECT_EQ(result->status, expected) << path << ": " << result->body;
  return nlohmann::json::parse(result->body, nullptr, false);
}

/// One shufa-server process: stdout on a pipe (for the port), stderr appended to a log file.
class ServerProcess {
 public:
  /// `no_auth`: the server runs with --no-auth; `listen`: HOST:PORT (port 0: any free one);
  /// `environment`: NAME=VALUE entries added to this process's environment for the server.
  ServerProcess(const fs::path& data_dir, const fs::path& log, double time_scale,
                bool no_auth = true, const std::string& listen = "127.0.0.1:0",
                const std::vector<std::string>& environment = {})
      : log_(log) {
    int pipe_fds[2];
    if (::pipe2(pipe_fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    std::vector<std::string> args = {SHUFA_SERVER_BINARY,
                                     "--listen",
                                     listen,
                                     "--data",
                                     data_dir.string(),
                                     "--armsim-time-scale",
                                     std::to_string(time_scale)};
    if (no_auth) args.push_back("--no-auth");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_addclosefrom_np(&actions, 3);  // no test sockets in the child
    std::vector<char*> argv;
    for (const auto& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
    argv.push_back(nullptr);
    std::vector<char*> envp;
    for (char** entry = environ; *entry; ++entry) envp.push_back(*entry);
    for (const auto& entry : environment) envp.push_back(const_cast<char*>(entry.c_str()));
    envp.push_back(nullptr);
    const int error = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    ::close(pipe_fds[1]);
    stdout_fd_ = pipe_fds[0];
    if (error != 0) {
      pid_ = -1;
      throw std::runtime_error(std::string("cannot run ") + SHUFA_SERVER_BINARY);
    }
    // "shufa-server: listening on http://127.0.0.1:PORT/" (after the token and controller).
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (port_ == 0 && Clock::now() < deadline) {
      pollfd ready{stdout_fd_, POLLIN, 0};
      if (::poll(&ready, 1, 200) <= 0) continue;
      char buffer[512];
      const ssize_t n = ::read(stdout_fd_, buffer, sizeof buffer);
      if (n <= 0) break;  // exited
      stdout_.append(buffer, static_cast<size_t>(n));
      const std::string marker = "listening on http://127.0.0.1:";
      if (const size_t at = stdout_.find(marker); at != std::string::npos) {
        const size_t end = stdout_.find('/', at + marker.size());
        if (end != std::string::npos) port_ = std::stoi(stdout_.substr(at + marker.size()));
      }
    }
    if (port_ == 0) {
      terminate(1);
      throw std::runtime_error("shufa-server printed no port: " + stdout_ + readFile(log_));
    }
  }
  ~ServerProcess() {
    if (running()) kill9();
    if (stdout_fd_ >= 0) ::close(stdout_fd_);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const std::string& output() const { return stdout_; }
  std::unique_ptr<httplib::Client> client() const {
    auto client = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client->set_connection_timeout(5, 0);
    client->set_read_timeout(60, 0);
    return client;
  }
  bool running() {
    if (pid_ < 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == 0) return true;
    pid_ = -1;
    return false;
  }
  void kill9() {
    if (pid_ < 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  /// SIGTERM; the exit code, or -1 when it died by a signal or did not exit in time.
  int terminate(double timeout_s = 10) {
    if (pid_ < 0) return -1;
    ::kill(pid_, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
      if (Clock::now() > deadline) {
        kill9();
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  /// Lines of the log that are not the access log ("GET /path 200"): start-up problems.
  std::vector<std::string> problems() const {
    std::vector<std::string> lines;
    std::istringstream in(readFile(log_));
    for (std::string line; std::getline(in, line);) {
      std::istringstream words(line);
      std::string method, path, status;
      words >> method >> path >> status;
      const bool access =
          (method == "GET" || method == "POST" || method == "PUT" || method == "DELETE") &&
          !path.empty() && path[0] == '/' && status.size() == 3;
      if (!access && !line.empty()) lines.push_back(line);
    }
    return lines;
  }

 private:
  fs::path log_;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  int port_ = 0;
  std::string stdout_;
};

/// PRAGMA integrity_check of a database file as another process (a restarted server) would
/// open it, WAL recovery included: "ok", or SQLite's findings.
inline std::string integrityCheck(const std::filesystem::path& database) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(database.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    const std::string why = db ? sqlite3_errmsg(db) : "cannot open";
    sqlite3_close(db);
    return "cannot open " + database.string() + ": " + why;
  }
  std::string findings;
  sqlite3_stmt* statement = nullptr;
  if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &statement, nullptr) == SQLITE_OK) {
    while (sqlite3_step(statement) == SQLITE_ROW) {
      if (!findings.empty()) findings += "; ";
      findings += reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
    }
  } else {
    findings = sqlite3_errmsg(db);
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return findings;
}

/// Runs shufa-server with `args` until it exits (at most timeout_s; then SIGKILL): its exit
/// code (-1 when killed), stdout and stderr appended to `log`.
inline int runServerToExit(const std::vector<std::string>& args, const std::filesystem::path& log,
                           double timeout_s = 30) {
  std::vector<std::string> all = {SHUFA_SERVER_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  std::vector<char*> argv;
  for (const auto& arg : all) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int error = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) throw std::runtime_error(std::string("cannot run ") + SHUFA_SERVER_BINARY);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace shufa::server::test_support
