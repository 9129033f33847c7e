#include "simulator.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <thread>

#include "controller.hpp"

namespace shufa::armsim {
namespace {

constexpr size_t kMaxLoggedMoves = 1'000'000;  // the oldest go first: memory stays bounded
constexpr size_t kMaxReceivedBytes = 4 << 20;  // tests read what was sent; bounded all the same
constexpr int kLongestPoll_ms = 1000;
constexpr auto kDropWait = std::chrono::seconds(5);
// grbl's and grblHAL's DEFAULT_X_MAX_RATE and DEFAULT_X_ACCELERATION (mm there, degrees here).
constexpr double kDefaultMaxRate_deg_min = 500, kDefaultAcceleration_deg_s2 = 10;
constexpr char kBusyMessage[] = "[MSG:shufa-armsim is busy: one client at a time]\r\n";

double degrees(double radians) { return radians * 180 / std::numbers::pi; }

Flavor flavorNamed(const std::string& name) {
  if (name == "grbl") return Flavor::kGrbl;
  if (name == "grblhal") return Flavor::kGrblHal;
  throw std::invalid_argument("flavor must be grbl or grblhal, not '" + name + "'");
}

void checkOptions(const SimulatorOptions& options) {
  if (options.port < 0 || options.port > 65535)
    throw std::invalid_argument("port must be 0-65535, not " + std::to_string(options.port));
  if (!std::isfinite(options.time_scale) || options.time_scale < 0)
    throw std::invalid_argument("time scale must be a number >= 0");
  if (options.rx_buffer_bytes < 2 || options.rx_buffer_bytes > (1 << 20))
    throw std::invalid_argument("rx buffer must be 2-1048576 bytes");
  if (options.planner_blocks < 1 || options.planner_blocks > 100000)
    throw std::invalid_argument("planner blocks must be 1-100000");
  if (options.power_on != "zero" && options.power_on != "home")
    throw std::invalid_argument("power-on must be zero or home, not '" + options.power_on + "'");
  if (options.settings != "defaults" && options.settings != "arm")
    throw std::invalid_argument("settings must be defaults or arm, not '" + options.settings + "'");
}

ControllerConfig configFor(const SimulatorOptions& options) {
  const control::Arm arm =
      options.arm.joints.empty() ? control::readArm(control::defaultArmPath()) : options.arm;
  if (arm.joints.size() < 4 || arm.joints.size() > kAxes)
    throw std::invalid_argument("arm '" + arm.name + "' has " + std::to_string(arm.joints.size()) +
                                " joints; shufa-armsim drives 4 to 6 (X Y Z A B C)");
  ControllerConfig config;
  config.flavor = flavorNamed(options.flavor);
  config.axes = config.flavor == Flavor::kGrbl ? 3 : static_cast<int>(arm.joints.size());
  config.rx_buffer_bytes = options.rx_buffer_bytes;
  config.planner_blocks = options.planner_blocks;
  config.time_scale = options.time_scale;
  config.power_on_homed = options.power_on == "home";
  config.homing_switches = options.homing;
  const bool firmware_defaults = options.settings == "defaults";
  for (int axis = 0; axis < static_cast<int>(arm.joints.size()); ++axis) {
    const control::Joint& joint = arm.joints[axis];
    config.min_deg[axis] = degrees(joint.min_rad);
    config.max_deg[axis] = degrees(joint.max_rad);
    config.max_rate_deg_s[axis] =
        firmware_defaults ? kDefaultMaxRate_deg_min / 60 : degrees(joint.max_velocity_rad_s);
    config.max_accel_deg_s2[axis] =
        firmware_defaults ? kDefaultAcceleration_deg_s2 : degrees(joint.max_acceleration_rad_s2);
    if (axis < static_cast<int>(arm.home_rad.size()))
      config.start_deg[axis] = degrees(arm.home_rad[axis]);
  }
  return config;
}

std::string address(const std::string& host, int port) {
  const bool ipv6 = host.find(':') != std::string::npos;
  return (ipv6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

int listenOn(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string where = "cannot listen on " + address(host, port) + ": ";
  if (const int error = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found))
    throw std::runtime_error(where + gai_strerror(error));
  int last_errno = 0;
  for (addrinfo* candidate = found; candidate; candidate = candidate->ai_next) {
    const int fd = socket(candidate->ai_family, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) {
      last_errno = errno;
      continue;
    }
    const int yes = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    if (bind(fd, candidate->ai_addr, candidate->ai_addrlen) == 0 && listen(fd, 8) == 0) {
      freeaddrinfo(found);
      return fd;
    }
    last_errno = errno;
    close(fd);
  }
  freeaddrinfo(found);
  throw std::runtime_error(where + std::strerror(last_errno));
}

int boundPort(int fd) {
  sockaddr_storage bound{};
  socklen_t length = sizeof bound;
  getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &length);
  if (bound.ss_family == AF_INET6) return ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
  return ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
}

}  // namespace

struct Simulator::Impl {
  explicit Impl(SimulatorOptions given)
      : options(std::move(given)),
        controller(configFor(options), [this](long line, const Joints& end_deg, double duration_s) {
          record(line, end_deg, duration_s);
        }) {}

  ~Impl() { closeLog(); }

  void record(long line, const Joints& end_deg, double duration_s);
  void openLog();
  void closeLog();
  void serve();
  int pollTimeout_ms() const;
  void wake() const;
  void drainWake() const;
  void acceptClient();
  void readClient();
  void writeClient();
  void closeClient(bool abrupt);
  void pump();
  void handleDropRequests();

  SimulatorOptions options;
  mutable std::mutex mutex;
  std::condition_variable dropped;
  Controller controller;  // everything below and the controller: under mutex
  std::deque<LoggedMove> moves;
  std::string received;  // every byte clients sent, the oldest dropped past kMaxReceivedBytes
  std::FILE* log_file = nullptr;
  int listen_fd = -1, client_fd = -1;
  int wake_read = -1, wake_write = -1;
  int bound_port = 0;
  bool started = false, stopping = false, stalled = false;
  long drop_requests = 0, drops_done = 0;
  std::thread thread;
};

void Simulator::Impl::record(long line, const Joints& end_deg, double duration_s) {
  moves.push_back({line, end_deg, duration_s});
  if (moves.size() > kMaxLoggedMoves) moves.pop_front();
  if (!log_file) return;
  std::fprintf(log_file, "%ld", line);
  for (int axis = 0; axis < controller.axes(); ++axis)
    std::fprintf(log_file, ",%.6f", end_deg[axis]);
  std::fprintf(log_file, ",%.6f\n", duration_s);
  std::fflush(log_file);
}

void Simulator::Impl::openLog() {
  if (options.log_path.empty()) return;
  log_file = std::fopen(options.log_path.c_str(), "w");
  if (!log_file)
    throw std::runtime_error("cannot write the joint log " + options.log_path + ": " +
                             std::strerror(errno));
  std::fputs("line", log_file);
  for (int axis = 0; axis < controller.axes(); ++axis)
    std::fprintf(log_file, ",%c_deg", "xyzabc"[axis]);
  std::fputs(",duration_s\n", log_file);
  std::fflush(log_file);
}

void Simulator::Impl::closeLog() {
  if (log_file) std::fclose(log_file);
  log_file = nullptr;
}

void Simulator::Impl::wake() const {
  const char byte = 1;
  [[maybe_unused]] const ssize_t written = write(wake_write, &byte, 1);  // full pipe: awake anyway
}

void Simulator::Impl::drainWake() const {
  char bytes[64];
  while (read(wake_read, bytes, sizeof bytes) > 0) {
  }
}

int Simulator::Impl::pollTimeout_ms() const {
  const auto next = controller.untilNextEvent();
  if (!next) return -1;
  const double ms = std::ceil(std::chrono::duration<double, std::milli>(*next).count());
  return static_cast<int>(std::clamp(ms, 0.0, double(kLongestPoll_ms)));
}

void Simulator::Impl::serve() {
  std::unique_lock lock(mutex);
  while (!stopping) {
    pollfd fds[3] = {{wake_read, POLLIN, 0}, {-1, 0, 0}, {-1, 0, 0}};
    if (!stalled) fds[1] = {listen_fd, POLLIN, 0};
    const int polled_client = client_fd;
    if (polled_client >= 0 && !stalled) {
      const short out = controller.output().empty() ? 0 : POLLOUT;
      fds[2] = {polled_client, static_cast<short>(POLLIN | out), 0};
    }
    const int timeout_ms = pollTimeout_ms();
    lock.unlock();
    poll(fds, 3, timeout_ms);
    lock.lock();
    if (stopping) break;
    drainWake();
    handleDropRequests();
    if (!stalled) {
      // The current client first: one that has just hung up is gone before the next one is
      // judged, so that a sender reconnecting at once is not told "busy".
      if (client_fd >= 0 && client_fd == polled_client &&
          (fds[2].revents & (POLLIN | POLLHUP | POLLERR)))
        readClient();
      if (fds[1].revents & POLLIN) acceptClient();
    }
    pump();
  }
  if (client_fd >= 0) closeClient(false);
}

void Simulator::Impl::pump() {
  if (stalled) {  // a hung controller answers nothing, but the arm finishes what it was given
    controller.advanceToNow();
    return;
  }
  for (int round = 0; round < 2; ++round) {  // writing can unblock a protocol held by output
    controller.service();
    writeClient();
  }
}

void Simulator::Impl::acceptClient() {
  const int fd = accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) return;
  if (client_fd >= 0) {
    [[maybe_unused]] const ssize_t sent =
        send(fd, kBusyMessage, sizeof kBusyMessage - 1, MSG_NOSIGNAL);
    close(fd);
    return;
  }
  const int yes = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  client_fd = fd;
  controller.connect();
}

void Simulator::Impl::readClient() {
  unsigned char bytes[4096];
  const ssize_t count = recv(client_fd, bytes, sizeof bytes, 0);
  if (count < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
  if (count <= 0) {
    closeClient(false);
    return;
  }
  controller.advanceToNow();
  received.append(reinterpret_cast<const char*>(bytes), static_cast<size_t>(count));
  if (received.size() > kMaxReceivedBytes) received.erase(0, received.size() - kMaxReceivedBytes);
  for (ssize_t i = 0; i < count; ++i) controller.receive(bytes[i]);
}

void Simulator::Impl::writeClient() {
  std::string& output = controller.output();
  while (client_fd >= 0 && !output.empty()) {
    const ssize_t sent = send(client_fd, output.data(), output.size(), MSG_NOSIGNAL);
    if (sent > 0) {
      output.erase(0, static_cast<size_t>(sent));
    } else if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      return;
    } else {
      closeClient(false);
    }
  }
}

void Simulator::Impl::closeClient(bool abrupt) {
  if (abrupt) {  // a reset, not an orderly end: the peer sees ECONNRESET or EOF at once
    const linger reset{1, 0};
    setsockopt(client_fd, SOL_SOCKET, SO_LINGER, &reset, sizeof reset);
  }
  close(client_fd);
  client_fd = -1;
  controller.disconnect();
}

void Simulator::Impl::handleDropRequests() {
  if (drops_done >= drop_requests) return;
  if (client_fd >= 0) closeClient(true);
  drops_done = drop_requests;
  dropped.notify_all();
}

Simulator::Simulator(SimulatorOptions options) {
  checkOptions(options);
  impl_ = std::make_unique<Impl>(std::move(options));
}

Simulator::~Simulator() { stop(); }

void Simulator::start() {
  std::lock_guard lock(impl_->mutex);
  Impl& impl = *impl_;
  if (impl.started) throw std::runtime_error("shufa-armsim: the simulator was started already");
  impl.openLog();
  try {
    impl.listen_fd = listenOn(impl.options.host, impl.options.port);
  } catch (...) {
    impl.closeLog();
    throw;
  }
  impl.bound_port = boundPort(impl.listen_fd);
  int wake_pipe[2];
  if (pipe2(wake_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
    close(impl.listen_fd);
    impl.listen_fd = -1;
    impl.closeLog();
    throw std::runtime_error(std::string("cannot make a pipe: ") + std::strerror(errno));
  }
  impl.wake_read = wake_pipe[0];
  impl.wake_write = wake_pipe[1];
  impl.started = true;
  impl.thread = std::thread([&impl] { impl.serve(); });
}

int Simulator::port() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->bound_port;
}

void Simulator::stop() {
  Impl& impl = *impl_;
  {
    std::lock_guard lock(impl.mutex);
    if (!impl.thread.joinable()) return;
    impl.stopping = true;
    impl.wake();
  }
  impl.thread.join();
  std::lock_guard lock(impl.mutex);
  for (int* fd : {&impl.listen_fd, &impl.wake_read, &impl.wake_write}) {
    if (*fd >= 0) close(*fd);
    *fd = -1;
  }
  impl.closeLog();
}

std::vector<LoggedMove> Simulator::log() const {
  std::lock_guard lock(impl_->mutex);
  impl_->controller.advanceToNow();
  return {impl_->moves.begin(), impl_->moves.end()};
}

Joints Simulator::position_deg() const {
  std::lock_guard lock(impl_->mutex);
  impl_->controller.advanceToNow();
  return impl_->controller.true_position_deg();
}

void Simulator::dropClient() {
  std::unique_lock lock(impl_->mutex);
  Impl& impl = *impl_;
  if (!impl.thread.joinable()) return;
  const long ticket = ++impl.drop_requests;
  impl.wake();
  impl.dropped.wait_for(lock, kDropWait,
                        [&] { return impl.drops_done >= ticket || impl.stopping; });
}

std::string Simulator::received() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->received;
}

void Simulator::setStalled(bool stalled) {
  std::lock_guard lock(impl_->mutex);
  impl_->stalled = stalled;
  if (impl_->thread.joinable()) impl_->wake();
}

void Simulator::injectErrorOn(const std::string& line, int code) {
  std::string cleaned;
  for (const char c : line)
    if (c != ' ') cleaned.push_back(c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c);
  std::lock_guard lock(impl_->mutex);
  impl_->controller.injectErrorOn(cleaned, code);
}

long Simulator::injectedLine() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->controller.injectedAt();
}

void Simulator::injectError(long line, int code) {
  std::lock_guard lock(impl_->mutex);
  impl_->controller.injectError(line, code);
}

}  // namespace shufa::armsim
