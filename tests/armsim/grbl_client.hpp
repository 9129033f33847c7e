// A small blocking TCP client for talking GRBL to shufa-armsim in tests (POSIX sockets,
// loopback), and a way to run the shufa-armsim binary with its stdout piped.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

extern char** environ;

namespace shufa::test {

class GrblClient {
 public:
  explicit GrblClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd_ < 0 || ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0)
      throw std::runtime_error("cannot connect to 127.0.0.1:" + std::to_string(port));
    const int yes = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  }
  ~GrblClient() { ::close(fd_); }
  GrblClient(const GrblClient&) = delete;
  GrblClient& operator=(const GrblClient&) = delete;

  void send(std::string_view bytes) {
    while (!bytes.empty()) {
      const ssize_t sent = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (sent <= 0) throw std::runtime_error("send failed");
      bytes.remove_prefix(static_cast<size_t>(sent));
    }
  }

  /// The next line without its \r\n; nullopt on timeout, end of stream or a reset.
  std::optional<std::string> readLine(double timeout_s = 5) {
    const auto deadline = deadlineAfter(timeout_s);
    for (;;) {
      if (const size_t end = buffer_.find('\n'); end != std::string::npos) {
        std::string line = buffer_.substr(0, end);
        buffer_.erase(0, end + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        return line;
      }
      if (!fill(deadline)) return std::nullopt;
    }
  }

  /// The lines answering one line: everything up to its ok, error:N or ALARM:N.
  std::vector<std::string> command(const std::string& line, double timeout_s = 5) {
    send(line + "\n");
    return readAnswer(timeout_s);
  }
  std::vector<std::string> readAnswer(double timeout_s = 5) {
    std::vector<std::string> lines;
    while (auto next = readLine(timeout_s)) {
      lines.push_back(*next);
      if (isAnswer(*next)) break;
    }
    return lines;
  }
  /// The last line of command(): ok, error:N, ALARM:N, or "" on timeout.
  std::string answer(const std::string& line, double timeout_s = 5) {
    const auto lines = command(line, timeout_s);
    return lines.empty() ? "" : lines.back();
  }

  /// Sends `?` and returns the status report (other lines before it are skipped).
  std::string status(double timeout_s = 5) {
    send("?");
    while (auto line = readLine(timeout_s))
      if (!line->empty() && line->front() == '<') return *line;
    return "";
  }

  /// Whether the server closed the connection within the time (buffered lines are dropped).
  bool closedByPeer(double timeout_s) {
    const auto deadline = deadlineAfter(timeout_s);
    while (fill(deadline)) buffer_.clear();
    return eof_;
  }

  static bool isAnswer(const std::string& line) {
    return line == "ok" || line.rfind("error:", 0) == 0 || line.rfind("ALARM:", 0) == 0;
  }

 private:
  using Clock = std::chrono::steady_clock;

  static Clock::time_point deadlineAfter(double seconds) {
    return Clock::now() +
           std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  }

  bool fill(Clock::time_point deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    pollfd ready{fd_, POLLIN, 0};
    if (left.count() <= 0 || ::poll(&ready, 1, static_cast<int>(left.count())) <= 0) return false;
    char bytes[4096];
    const ssize_t count = ::recv(fd_, bytes, sizeof bytes, 0);
    if (count <= 0) {
      eof_ = true;
      return false;
    }
    buffer_.append(bytes, static_cast<size_t>(count));
    return true;
  }

  int fd_ = -1;
  std::string buffer_;
  bool eof_ = false;
};

/// The state of a status report: `<Run|...` -> "Run".
inline std::string stateOf(const std::string& report) {
  const size_t bar = report.find('|');
  return report.size() > 1 && bar != std::string::npos ? report.substr(1, bar - 1) : "";
}

/// The MPos values of a status report.
inline std::vector<double> mposOf(const std::string& report) {
  std::vector<double> values;
  const size_t start = report.find("MPos:");
  if (start == std::string::npos) return values;
  const std::string field = report.substr(start + 5, report.find('|', start) - start - 5);
  size_t pos = 0;
  while (pos < field.size()) {
    size_t used = 0;
    values.push_back(std::stod(field.substr(pos), &used));
    pos += used + 1;
  }
  return values;
}

/// A child process with its stdout on a pipe.
struct Child {
  pid_t pid = -1;
  int stdout_fd = -1;

  static Child spawn(const std::vector<std::string>& args) {
    int pipe_fds[2];
    if (::pipe(pipe_fds) != 0) throw std::runtime_error("pipe failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
    std::vector<char*> argv;
    for (const auto& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
    argv.push_back(nullptr);
    Child child;
    const int error = posix_spawn(&child.pid, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(pipe_fds[1]);
    child.stdout_fd = pipe_fds[0];
    if (error != 0) throw std::runtime_error("cannot run " + args[0]);
    return child;
  }

  /// The first stdout line, or "" if none came in time.
  std::string readLine(double timeout_s) const {
    std::string line;
    char c = 0;
    pollfd ready{stdout_fd, POLLIN, 0};
    while (::poll(&ready, 1, static_cast<int>(timeout_s * 1000)) > 0 &&
           ::read(stdout_fd, &c, 1) == 1 && c != '\n')
      line += c;
    return line;
  }

  /// Sends the signal and returns the exit code (-1: killed by a signal, or still running).
  int stop(int signal_number, double timeout_s = 5) {
    ::kill(pid, signal_number);
    int status = 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (::waitpid(pid, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        return -1;
      }
      ::usleep(10000);
    }
    ::close(stdout_fd);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
};

}  // namespace shufa::test
