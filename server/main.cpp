// shufa-server: the studio's HTTP server (docs/api.md). Flags are fixed: other tools use them.
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include "app.hpp"

namespace {

constexpr const char* kUsage =
    "usage: shufa-server [--listen HOST:PORT] [--data DIR] [--no-auth] [--controller URL]\n"
    "                    [--armsim-time-scale X] [--web DIR] [--public-host NAME ...]\n"
    "  Serves the shufa API (docs/api.md) and the web UI.\n"
    "  --listen HOST:PORT       address (default 127.0.0.1:8080; $SHUFA_LISTEN)\n"
    "  --data DIR               data directory: SQLite database, images, token\n"
    "                           (default ./shufa-data; $SHUFA_DATA)\n"
    "  --no-auth                no token on mutating routes (loopback only)\n"
    "  --controller URL         the arm controller, tcp://HOST:PORT or\n"
    "                           serial:///dev/ttyUSB0?baud=115200 ($SHUFA_CONTROLLER;\n"
    "                           default: a built-in arm simulator on loopback)\n"
    "  --armsim-time-scale X    built-in simulator speed (wall s per simulated s; default 1)\n"
    "  --decompose-budget S     seconds one upload's decomposition may take (default 2);  \n"
    "                           past it the upload is refused with 422\n"
    "  --web DIR                static files (default: $SHUFA_WEB_DIR, else web/ of the\n"
    "                           share/shufa folder beside the executable or of the\n"
    "                           install prefix)\n"
    "  --public-host NAME       a Host name clients may use besides the loopback ones and\n"
    "                           the listen address (repeatable; $SHUFA_PUBLIC_HOSTS, comma\n"
    "                           separated); other Hosts get 421 (DNS rebinding)\n"
    "  $SHUFA_ARMS_BUILTIN      the built-in arms folder (default: assets/arms/ of the\n"
    "                           share/shufa folder, as --web)\n";

shufa::server::App* running_app = nullptr;

/// A data directory made by an earlier version (0755, database 0644) is narrowed too.
void keepPrivate(const std::filesystem::path& data_dir) {
  namespace fs = std::filesystem;
  std::error_code ignored;
  fs::permissions(data_dir, fs::perms::owner_all, fs::perm_options::replace, ignored);
  for (const char* name : {"shufa.sqlite3", "shufa.sqlite3-wal", "shufa.sqlite3-shm"})
    if (fs::exists(data_dir / name, ignored))
      fs::permissions(data_dir / name, fs::perms::owner_read | fs::perms::owner_write,
                      fs::perm_options::replace, ignored);
}

void onSignal(int) {
  // httplib's stop() only flips flags and shuts the listening socket down.
  if (running_app) running_app->stop();
}

bool parseListen(const std::string& text, shufa::server::ServerOptions& options) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  const std::string port = text.substr(colon + 1);
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos) {
    return false;
  }
  options.port = std::stoi(port);
  if (options.port > 65535) return false;
  options.host = text.substr(0, colon);
  if (options.host.size() > 2 && options.host.front() == '[') {
    options.host = options.host.substr(1, options.host.size() - 2);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  shufa::server::ServerOptions options;
  if (const char* v = std::getenv("SHUFA_DATA"); v && *v) options.data_dir = v;
  if (const char* v = std::getenv("SHUFA_CONTROLLER"); v && *v) options.controller_url = v;
  if (const char* v = std::getenv("SHUFA_PUBLIC_HOSTS"); v && *v) {
    std::string names = v;
    for (size_t start = 0; start <= names.size();) {
      const size_t comma = std::min(names.find(',', start), names.size());
      if (comma > start) options.public_hosts.push_back(names.substr(start, comma - start));
      start = comma + 1;
    }
  }
  if (const char* v = std::getenv("SHUFA_LISTEN"); v && *v && !parseListen(v, options)) {
    std::cerr << "shufa-server: $SHUFA_LISTEN must be HOST:PORT, got '" << v << "'\n";
    return 2;
  }
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (arg == "--listen" && has_value) {
      if (!parseListen(argv[++i], options)) {
        std::cerr << "shufa-server: --listen needs HOST:PORT, got '" << argv[i] << "'\n";
        return 2;
      }
    } else if (arg == "--data" && has_value) {
      options.data_dir = argv[++i];
    } else if (arg == "--no-auth") {
      options.no_auth = true;
    } else if (arg == "--controller" && has_value) {
      options.controller_url = argv[++i];
    } else if (arg == "--web" && has_value) {
      options.web_dir = argv[++i];
    } else if (arg == "--public-host" && has_value) {
      options.public_hosts.push_back(argv[++i]);
    } else if (arg == "--decompose-budget" && has_value) {
      char* end = nullptr;
      options.decompose_budget_s = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(options.decompose_budget_s > 0)) {
        std::cerr << "shufa-server: --decompose-budget needs a number of seconds > 0\n";
        return 2;
      }
    } else if (arg == "--armsim-time-scale" && has_value) {
      char* end = nullptr;
      options.armsim_time_scale = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(options.armsim_time_scale >= 0)) {
        std::cerr << "shufa-server: --armsim-time-scale needs a number >= 0\n";
        return 2;
      }
    } else {
      std::cerr << "shufa-server: unknown or incomplete option '" << arg << "' (see --help)\n";
      return 2;
    }
  }
  if (options.no_auth && !shufa::server::isLoopback(options.host)) {
    std::cerr << "shufa-server: --no-auth is allowed only on loopback, not on " << options.host
              << "\n";
    return 2;
  }
  // The data directory holds the token and the studio's work: this user's alone (0700, 0600).
  ::umask(077);
  try {
    shufa::server::App app(options);
    keepPrivate(options.data_dir);
    const int port = app.bind();
    running_app = &app;
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    if (app.tokenCreated()) {
      const std::string file = (options.data_dir / "token").string();
      // Only to a terminal: `shufa-server > log` would keep it in a file others may read.
      if (::isatty(STDOUT_FILENO))
        std::cout << "shufa-server: access token (shown once; kept in " << file
                  << "): " << app.token() << "\n";
      else
        std::cout << "shufa-server: a new access token is in " << file << " (mode 0600)\n";
    }
    std::cout << "shufa-server: controller " << app.controllerUrl() << "\n";
    std::cout << "shufa-server: listening on http://" << options.host << ":" << port << "/"
              << std::endl;
    app.listen();
    running_app = nullptr;
    return 0;
  } catch (const std::exception& error) {
    std::cerr << "shufa-server: " << error.what() << "\n";
    return 1;
  }
}
