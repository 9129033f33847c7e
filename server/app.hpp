// shufa-server: HTTP (cpp-httplib) to engine calls, with storage (SQLite, files) and the
// job runner. Holds no algorithm: decomposition, classification, planning and streaming are
// the engine's. Routes: docs/api.md.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace shufa::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0: any free port.
  std::filesystem::path data_dir = "shufa-data";
  bool no_auth = false;                     ///< Allowed only on loopback.
  std::string controller_url;               ///< Empty: the built-in arm simulator.
  double armsim_time_scale = 1;             ///< Built-in simulator: wall s per simulated s.
  std::filesystem::path web_dir;            ///< Static files; empty: the source tree's web/.
  std::size_t max_upload_bytes = 20 << 20;  ///< Larger bodies are refused (413).
  /// Time one upload's decomposition may take; past it the upload is refused (422).
  double decompose_budget_s = 2;
  /// Host names (or addresses) the server answers to besides the loopback ones and a listen
  /// address that is not a wildcard (--public-host, repeatable): a request naming another
  /// Host (a DNS-rebinding page's) is refused with 421.
  std::vector<std::string> public_hosts;
};

/// Whether a host is the loopback interface: the name `localhost`, an IPv4 literal in
/// 127.0.0.0/8 or `::1`; no other name, whatever it resolves to.
bool isLoopback(const std::string& host);
/// The host of a Host header, without the port and IPv6 brackets, lower case.
std::string hostName(const std::string& host_header);
/// Whether a request's Origin header is the server itself: "http://" + its Host header, the
/// host a loopback name (a --no-auth server's own pages).
bool isOwnOrigin(const std::string& origin, const std::string& host_header);

/// Connections the kernel queues for accept() (httplib's own is 5).
inline constexpr int kListenBacklog = 128;

class App {
 public:
  /// Opens the data directory, loads the default model, style list and arms, starts the
  /// built-in arm simulator when no controller is given. Throws std::runtime_error with a
  /// clear message (unwritable data directory, --no-auth off loopback, ...).
  explicit App(ServerOptions options);
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  /// Binds; returns the bound port. Throws when the address cannot be bound.
  int bind();
  /// Serves until stop() (blocks).
  void listen();
  void stop();
  /// The token mutating routes need, and whether this start created it.
  const std::string& token() const;
  bool tokenCreated() const;
  std::string controllerUrl() const;

  struct Impl;  ///< Opaque: the server's state and routes (server/app_impl.hpp).

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace shufa::server
