// Transports: URL parsing, TCP (getaddrinfo, non-blocking connect, TCP_NODELAY) and serial
// ports (termios raw 8N1). Both are a non-blocking file descriptor driven by poll(), so that
// no read or write blocks longer than its timeout.
#include "dispatch/dispatch.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <utility>

namespace shufa::dispatch {
namespace {

constexpr std::string_view kTcpPrefix = "tcp://";
constexpr std::string_view kSerialPrefix = "serial://";
constexpr std::string_view kUrlForms = "use tcp://HOST:PORT or serial:///dev/DEVICE?baud=115200";

[[noreturn]] void fail(const std::string& url, const std::string& what) {
  throw DispatchError("bad controller URL '" + url + "': " + what);
}

std::string systemError(int error) { return std::strerror(error); }

int parsePort(const std::string& url, std::string_view text) {
  int port = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), port);
  if (text.empty() || error != std::errc() || end != text.data() + text.size() || port < 1 ||
      port > 65535)
    fail(url, "port '" + std::string(text) + "' is not a number from 1 to 65535");
  return port;
}

TransportUrl parseTcp(const std::string& url, std::string_view rest) {
  TransportUrl parsed;
  parsed.scheme = TransportUrl::Scheme::Tcp;
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  std::size_t colon;
  if (!rest.empty() && rest.front() == '[') {  // [IPv6]:port
    const std::size_t close = rest.find(']');
    if (close == std::string_view::npos) fail(url, "unclosed '[' in the host");
    parsed.host = std::string(rest.substr(1, close - 1));
    colon = close + 1 < rest.size() && rest[close + 1] == ':' ? close + 1 : std::string_view::npos;
  } else {
    colon = rest.rfind(':');
    parsed.host = std::string(rest.substr(0, colon));
  }
  if (parsed.host.empty()) fail(url, "no host; " + std::string(kUrlForms));
  if (colon == std::string_view::npos) fail(url, "no port (tcp://HOST:PORT)");
  parsed.port = parsePort(url, rest.substr(colon + 1));
  if (parsed.host.find_first_of("/?#@ ") != std::string::npos)
    fail(url, "host '" + parsed.host + "' holds a character a host name cannot");
  return parsed;
}

int parseBaud(const std::string& url, std::string_view text) {
  int baud = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), baud);
  const auto& known = bauds();
  if (text.empty() || error != std::errc() || end != text.data() + text.size() ||
      std::find(known.begin(), known.end(), baud) == known.end()) {
    std::string list;
    for (const int rate : known) list += (list.empty() ? "" : ", ") + std::to_string(rate);
    fail(url, "baud '" + std::string(text) + "' is not a standard rate (" + list + ")");
  }
  return baud;
}

TransportUrl parseSerial(const std::string& url, std::string_view rest) {
  TransportUrl parsed;
  parsed.scheme = TransportUrl::Scheme::Serial;
  const std::size_t question = rest.find('?');
  parsed.device = std::string(rest.substr(0, question));
  if (parsed.device.empty() || parsed.device.front() != '/')
    fail(url, "the device must be an absolute path (serial:///dev/ttyUSB0)");
  if (question == std::string_view::npos) return parsed;
  std::string_view query = rest.substr(question + 1);
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view option = query.substr(0, amp);
    if (option.substr(0, 5) == "baud=")
      parsed.baud = parseBaud(url, option.substr(5));
    else
      fail(url, "unknown option '" + std::string(option) + "' (only baud=RATE)");
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
  }
  return parsed;
}

speed_t speedConstant(int baud) {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    default:
      return B0;
  }
}

int pollTimeoutMs(double timeout_s) {
  if (!(timeout_s > 0)) return 0;
  return static_cast<int>(std::min(std::ceil(timeout_s * 1000), 3'600'000.0));
}

// What both transports share: a non-blocking descriptor, read and written through poll().
class FdTransport : public Transport {
 public:
  explicit FdTransport(std::string url) : url_(std::move(url)) {}
  ~FdTransport() override { FdTransport::close(); }

  bool isOpen() const override { return fd_ >= 0; }

  void write(std::string_view bytes, double timeout_s) override {
    using Clock = std::chrono::steady_clock;
    auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (!bytes.empty()) {
      requireOpen();
      const ssize_t written = sendOrWrite(fd_, bytes, is_socket_);
      if (written > 0) {
        bytes.remove_prefix(static_cast<std::size_t>(written));
        deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
        continue;
      }
      if (written < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)
        throw DispatchError("writing to " + url_ + " failed: " + systemError(errno));
      const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (left <= 0) throw DispatchError("writing to " + url_ + " made no progress: timed out");
      waitFor(POLLOUT, left);
    }
  }

  std::string read(double timeout_s) override {
    requireOpen();
    if (!waitFor(POLLIN, timeout_s)) return {};
    char buffer[4096];
    const ssize_t got = ::read(fd_, buffer, sizeof buffer);
    if (got > 0) return std::string(buffer, static_cast<std::size_t>(got));
    // A serial line that hangs up (the adapter unplugged, the pty's other side closed) reads
    // end of file or EIO: the device is gone, not the controller's choice.
    if (got == 0 && !is_socket_)
      throw DispatchError("connection to " + url_ + " lost (device gone: hung up)");
    if (got == 0) throw DispatchError("connection to " + url_ + " closed by the controller");
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return {};
    if (errno == EIO) throw DispatchError("connection to " + url_ + " lost (device gone)");
    throw DispatchError("reading from " + url_ + " failed: " + systemError(errno));
  }

  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  std::string describe() const override { return url_; }

 protected:
  // MSG_NOSIGNAL: a dropped peer must be an error, not a SIGPIPE killing the process.
  static ssize_t sendOrWrite(int fd, std::string_view bytes, bool is_socket) {
    if (is_socket) return ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    return ::write(fd, bytes.data(), bytes.size());
  }

  void requireOpen() const {
    if (fd_ < 0) throw DispatchError("not connected to " + url_);
  }

  // Whether the descriptor is ready for `events` within timeout_s; errors and hang-ups count
  // as ready so that the following read or write reports them.
  bool waitFor(short events, double timeout_s) const {
    pollfd entry{fd_, events, 0};
    const int ready = ::poll(&entry, 1, pollTimeoutMs(timeout_s));
    if (ready < 0 && errno != EINTR)
      throw DispatchError("waiting on " + url_ + " failed: " + systemError(errno));
    return ready > 0;
  }

  std::string url_;
  int fd_ = -1;
  bool is_socket_ = false;
};

class TcpTransport : public FdTransport {
 public:
  TcpTransport(std::string url, std::string host, int port)
      : FdTransport(std::move(url)), host_(std::move(host)), port_(port) {
    is_socket_ = true;
  }

  void connect(double timeout_s) override {
    close();
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    const int status = ::getaddrinfo(host_.c_str(), std::to_string(port_).c_str(), &hints, &found);
    if (status != 0)
      throw DispatchError("cannot resolve " + host_ + " for " + url_ + ": " + gai_strerror(status));
    std::string last_error = "no address";
    for (addrinfo* address = found; address && fd_ < 0; address = address->ai_next)
      last_error = tryAddress(*address, timeout_s);
    ::freeaddrinfo(found);
    if (fd_ < 0) throw DispatchError("cannot connect to " + url_ + ": " + last_error);
  }

 private:
  // Connects to one address (fd_ set on success); the error text otherwise.
  std::string tryAddress(const addrinfo& address, double timeout_s) {
    const int fd =
        ::socket(address.ai_family, address.ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) return systemError(errno);
    fd_ = fd;
    if (::connect(fd, address.ai_addr, address.ai_addrlen) != 0 && errno != EINPROGRESS)
      return failAddress(systemError(errno));
    if (!waitFor(POLLOUT, timeout_s)) return failAddress("timed out");
    int error = 0;
    socklen_t size = sizeof error;
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &size);
    if (error != 0) return failAddress(systemError(error));
    // Lines and realtime bytes are tiny: Nagle's delay would slow every acknowledgement.
    const int on = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof on);
    return {};
  }

  std::string failAddress(std::string error) {
    close();
    return error;
  }

  std::string host_;
  int port_;
};

class SerialTransport : public FdTransport {
 public:
  SerialTransport(std::string url, std::string device, int baud)
      : FdTransport(std::move(url)), device_(std::move(device)), baud_(baud) {}

  void connect(double /*timeout_s*/) override {
    close();
    fd_ = ::open(device_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) throw DispatchError("cannot open " + device_ + ": " + systemError(errno));
    try {
      configure();
    } catch (...) {
      close();
      throw;
    }
  }

 private:
  void configure() {
    termios settings{};
    if (::tcgetattr(fd_, &settings) != 0)
      throw DispatchError(device_ + " is not a terminal: " + systemError(errno));
    ::cfmakeraw(&settings);  // no echo, no line editing, no CR/LF translation, 8 bits
    settings.c_cflag &= ~static_cast<tcflag_t>(PARENB | CSTOPB | CSIZE | CRTSCTS);
    settings.c_cflag |= CS8 | CLOCAL | CREAD;
    settings.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
    settings.c_cc[VMIN] = 0;  // poll() does the waiting
    settings.c_cc[VTIME] = 0;
    const speed_t speed = speedConstant(baud_);
    if (::cfsetispeed(&settings, speed) != 0 || ::cfsetospeed(&settings, speed) != 0 ||
        ::tcsetattr(fd_, TCSANOW, &settings) != 0)
      throw DispatchError("cannot set " + device_ + " to " + std::to_string(baud_) +
                          " baud 8N1: " + systemError(errno));
    ::tcflush(fd_, TCIOFLUSH);  // drop what arrived before we listened
  }

  std::string device_;
  int baud_;
};

}  // namespace

const std::vector<int>& bauds() {
  static const std::vector<int> kBauds = {1200,  2400,   4800,   9600,   19200,  38400,
                                          57600, 115200, 230400, 460800, 500000, 921600};
  return kBauds;
}

TransportUrl parseTransportUrl(const std::string& url) {
  const std::string_view text = url;
  if (text.substr(0, kTcpPrefix.size()) == kTcpPrefix)
    return parseTcp(url, text.substr(kTcpPrefix.size()));
  if (text.substr(0, kSerialPrefix.size()) == kSerialPrefix)
    return parseSerial(url, text.substr(kSerialPrefix.size()));
  const std::size_t colon = text.find("://");
  if (colon == std::string_view::npos) fail(url, "no scheme; " + std::string(kUrlForms));
  fail(url,
       "unknown scheme '" + std::string(text.substr(0, colon)) + "'; " + std::string(kUrlForms));
}

std::unique_ptr<Transport> makeTransport(const std::string& url) {
  const TransportUrl parsed = parseTransportUrl(url);
  if (parsed.scheme == TransportUrl::Scheme::Tcp)
    return std::make_unique<TcpTransport>(url, parsed.host, parsed.port);
  return std::make_unique<SerialTransport>(url, parsed.device, parsed.baud);
}

std::unique_ptr<Transport> openTransport(const std::string& url, double timeout_s) {
  auto transport = makeTransport(url);
  transport->connect(timeout_s);
  return transport;
}

}  // namespace shufa::dispatch
