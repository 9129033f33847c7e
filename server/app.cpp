#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <algorithm>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "app_impl.hpp"
#include "connection_threads.hpp"
#include "core/resources.hpp"
#include "learn/dataset.hpp"
#include "storage/files.hpp"
#include "style/style.hpp"

#ifndef SHUFA_VERSION
#define SHUFA_VERSION "0.1.0"
#endif

namespace shufa::server {

namespace fs = std::filesystem;
using nlohmann::json;

bool isLoopback(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr address{};
  // inet_pton takes only the dotted quad: 127.studio.example is a name, not loopback.
  return ::inet_pton(AF_INET, host.c_str(), &address) == 1 && (ntohl(address.s_addr) >> 24) == 127;
}

std::string hostName(const std::string& host_header) {
  std::string name = host_header;
  if (!name.empty() && name.front() == '[') {
    const size_t close = name.find(']');
    name = close == std::string::npos ? std::string() : name.substr(1, close - 1);
  } else if (const size_t colon = name.rfind(':'); colon != std::string::npos) {
    name = name.substr(0, colon);
  }
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

bool isOwnOrigin(const std::string& origin, const std::string& host_header) {
  if (host_header.empty() || origin != "http://" + host_header) return false;
  // A loopback name only: a rebinding DNS name (evil.example resolving to 127.0.0.1) sends
  // a Host that matches its Origin, but not a loopback one.
  return isLoopback(hostName(host_header));
}

App::Impl::Impl(ServerOptions given) : options(std::move(given)), store(options.data_dir) {
  if (options.no_auth && !isLoopback(options.host)) {
    throw std::runtime_error("--no-auth is allowed only on loopback, not on " + options.host);
  }
  token = store.token(&token_created);
  store.failInterruptedJobs();
  store.failInterruptedModels();
  if (fs::exists(learn::defaultClassifierPath())) {
    classifier_ = std::make_shared<const learn::StrokeClassifier>(
        learn::StrokeClassifier::load(learn::defaultClassifierPath()));
  }
  if (const auto active = store.setting("active_model"); active && *active != "default") {
    try {
      activateModel(*active, (modelsDir() / (*active + ".model")).string());
    } catch (const std::exception& error) {
      std::cerr << "shufa-server: the active model " << *active
                << " cannot be loaded, using the default: " << error.what() << "\n";
    }
  }
  order_model = order::StrokeOrderModel::load(order::defaultModelPath());
  startController();
  render_worker = std::make_unique<RenderWorker>();
  trainer = std::make_unique<ModelTrainer>([this](const std::string& id, const TrainingStatus& s) {
    try {
      auto row = store.model(id);
      if (!row) return;
      row->state = s.state;
      row->progress = s.progress;
      row->stage = s.stage;
      row->error = s.error;
      row->report_json = s.report.dump();
      if (isFinal(s.state)) row->finished_at = detail::utcNow();
      store.updateModel(*row);
    } catch (const std::exception& error) {
      std::cerr << "shufa-server: model " << id << ": " << error.what() << "\n";
    }
  });
  addSystemRoutes();
  addCharacterRoutes();
  addJobRoutes();
  addStyleRoutes();
  addLearnRoutes();
  addControllerRoutes();
  addRenderRoutes();
  // Last: a body sent to no route is read within the limit too (httplib would read it whole).
  for (const Method method : {Method::kPost, Method::kPut})
    guard(method, "/.*", [](const httplib::Request& request, httplib::Response&) {
      throw HttpError(404, "not found: " + request.path);
    });
  const fs::path web =
      options.web_dir.empty() ? core::resourcePath("SHUFA_WEB_DIR", "web") : options.web_dir;
  if (fs::is_directory(web)) http.set_mount_point("/", web.string());
}

App::Impl::~Impl() {
  http.stop();  // no stream waits for a frame once the worker is gone
  render_worker.reset();
  trainer.reset();  // before the store it reports to
  runner.reset();
}

void App::Impl::startController() {
  // The built-in simulator always runs, so that "builtin" can be chosen at any time.
  armsim::SimulatorOptions sim;
  sim.time_scale = options.armsim_time_scale;
  // Homed and configured from the arm file, so that the embedded default writes at once.
  sim.power_on = "home";
  sim.settings = "arm";
  simulator = std::make_unique<armsim::Simulator>(sim);
  simulator->start();
  const std::string builtin = "tcp://127.0.0.1:" + std::to_string(simulator->port());
  std::string url = options.controller_url;
  if (url.empty()) {
    const auto saved = store.setting("controller_url");
    url = saved && *saved != "builtin" ? *saved : builtin;
  }
  if (url != builtin) dispatch::parseTransportUrl(url);
  runner = std::make_unique<JobRunner>(url, [this](const std::string& id, const JobStatus& status) {
    if (isMachineJobId(id)) return;  // a park belongs to the controller, not to a character
    try {
      store.updateJob(id, status.state, status.progress, status.error, status.last_acked_line,
                      runJson(status).dump());
    } catch (const std::exception& error) {
      std::cerr << "shufa-server: job " << id << ": " << error.what() << "\n";
    }
  });
}

fs::path App::Impl::builtinArmsDir() {
  return core::resourcePath("SHUFA_ARMS_BUILTIN", "assets/arms");
}

fs::path App::Impl::armFile(const std::string& name) const {
  if (!style::isValidStyleName(name)) return {};
  for (const fs::path& dir : {armsDir(), builtinArmsDir()}) {
    const fs::path file = dir / (name + ".json");
    if (fs::is_regular_file(file)) return file;
  }
  return {};
}

std::shared_ptr<const learn::StrokeClassifier> App::Impl::classifier() const {
  std::lock_guard lock(classifier_mutex_);
  return classifier_;
}

std::pair<std::shared_ptr<const learn::StrokeClassifier>, std::string> App::Impl::activeClassifier()
    const {
  std::lock_guard lock(classifier_mutex_);
  return {classifier_, active_model_};
}

std::string App::Impl::activeModelId() const {
  std::lock_guard lock(classifier_mutex_);
  return active_model_;
}

void App::Impl::activateModel(const std::string& id, const std::string& path) {
  auto loaded =
      std::make_shared<const learn::StrokeClassifier>(learn::StrokeClassifier::load(path));
  std::lock_guard lock(classifier_mutex_);
  classifier_ = std::move(loaded);
  active_model_ = id;
}

void App::Impl::activateAndRemember(const std::string& id, const std::string& path) {
  std::lock_guard lock(activation_mutex_);
  const std::string previous = activeModelId();
  activateModel(id, path);
  try {
    store.setSetting("active_model", id);
  } catch (...) {
    // Not stored: the next start would load the previous model, so keep using it now.
    const std::string previous_path = previous == "default"
                                          ? learn::defaultClassifierPath()
                                          : (modelsDir() / (previous + ".model")).string();
    try {
      activateModel(previous, previous_path);
    } catch (const std::exception&) {
      // The previous file is gone too: the new model stays; the error below is still reported.
    }
    throw;
  }
}

void App::Impl::stream(httplib::Response& response, const std::string& content_type,
                       std::function<bool(httplib::DataSink&)> next) {
  if (open_streams_->fetch_add(1) >= kMaxStreams) {
    open_streams_->fetch_sub(1);
    throw HttpError(503, "too many open streams (" + std::to_string(kMaxStreams) +
                             "): close a preview or an event stream and try again");
  }
  response.set_header("Cache-Control", "no-cache");
  response.set_chunked_content_provider(
      content_type,
      [next = std::move(next)](size_t, httplib::DataSink& sink) {
        try {
          return next(sink);
        } catch (...) {
          return false;  // httplib does not catch here: a throw would end the process
        }
      },
      [open = open_streams_](bool) { open->fetch_sub(1); });
}

namespace {

/// A job's or a model's final state as its JSON names it: an event stream ends there.
bool isFinalStateName(const std::string& name) {
  const auto job = jobStateNamed(name);
  const auto model = modelStateNamed(name);
  return (job && isFinal(*job)) || (model && isFinal(*model));
}

}  // namespace

void App::Impl::eventStream(httplib::Response& response, const std::string& name,
                            std::function<json()> snapshot) {
  auto last = std::make_shared<std::string>();
  auto sent_at = std::make_shared<std::chrono::steady_clock::time_point>();
  stream(response, "text/event-stream",
         [name, snapshot = std::move(snapshot), last, sent_at](httplib::DataSink& sink) {
           for (;;) {
             const json now_json = snapshot();
             const std::string text = dumpJson(now_json);
             const auto now = std::chrono::steady_clock::now();
             if (text != *last || now - *sent_at > std::chrono::seconds(5)) {
               *last = text;
               *sent_at = now;
               const std::string event = "event: " + name + "\ndata: " + text + "\n\n";
               if (!sink.write(event.data(), event.size())) return false;
               if (isFinalStateName(now_json.value("state", ""))) sink.done();
               return true;  // called again for the next event
             }
             if (!sink.is_writable()) return false;
             std::this_thread::sleep_for(std::chrono::milliseconds(200));
           }
         });
}

namespace {

/// Whether a request says a body follows (Content-Length above 0, or chunked).
bool carriesBody(const httplib::Request& request) {
  return request.has_header("Transfer-Encoding") ||
         request.get_header_value<uint64_t>("Content-Length") > 0;
}

std::string tooLargeMessage(size_t limit_bytes) {
  return "the request body is too large (at most " + std::to_string(limit_bytes >> 20) + " MiB)";
}

/// Answers with the error and closes the connection after it, so that a body left unread
/// (refused before reading, or cut at the limit) is never read as the next request. httplib
/// 0.11 closes a kept-alive connection only when writing the answer fails, so the body goes
/// out through a provider that reports failure once all of it is written.
void sendErrorAndClose(httplib::Response& response, int status, const std::string& message) {
  sendError(response, status, message);
  auto body = std::make_shared<std::string>(std::move(response.body));
  response.body.clear();
  response.headers.erase("Content-Type");
  response.set_header("Connection", "close");
  response.set_content_provider(body->size(), "application/json",
                                [body](size_t offset, size_t length, httplib::DataSink& sink) {
                                  sink.write(body->data() + offset, length);
                                  return false;
                                });
}

/// Reads the request's body (raw or multipart) as httplib would, counting every byte against
/// the limit whether it came with Content-Length or chunked: httplib 0.11 reads a chunked
/// body whole, past any limit. Returns 0 when read, else the status to answer with.
int readBodyWithin(const httplib::ContentReader& reader, httplib::Request& request,
                   size_t limit_bytes) {
  size_t total_bytes = 0;
  bool too_large = false;
  auto count = [&](size_t n) {
    total_bytes += n;
    too_large = total_bytes > limit_bytes;
    return !too_large;
  };
  bool read = false;
  if (request.is_multipart_form_data()) {
    std::vector<httplib::MultipartFormData> parts;
    read = reader(
        [&](const httplib::MultipartFormData& part) {
          parts.push_back(part);
          return true;
        },
        [&](const char* data, size_t n) {
          if (parts.empty() || !count(n)) return false;
          parts.back().content.append(data, n);
          return true;
        });
    for (httplib::MultipartFormData& part : parts)
      request.files.emplace(part.name, std::move(part));
  } else {
    read = reader([&](const char* data, size_t n) {
      if (!count(n)) return false;
      request.body.append(data, n);
      return true;
    });
  }
  if (too_large) return 413;
  return read ? 0 : 400;
}

}  // namespace

void App::Impl::guard(Method method, const std::string& pattern, Handler handler) {
  // Storage and internal errors name the server's own files: to the log whole, to the client
  // with the data directory as DATA.
  const auto hidden = [this](const std::exception& error) {
    std::string message = error.what();
    std::string line = "shufa-server: " + message + "\n";
    std::replace_if(
        line.begin(), line.end() - 1, [](char c) { return static_cast<unsigned char>(c) < 0x20; },
        ' ');
    std::fwrite(line.data(), 1, line.size(), stderr);
    for (const std::string& dir : {store.dataDir().string(), options.data_dir.string()})
      message = withoutPath(message, dir, "DATA");
    return message;
  };
  auto wrapped = [handler, hidden](const httplib::Request& request, httplib::Response& response) {
    try {
      handler(request, response);
    } catch (const HttpError& error) {
      sendError(response, error.status, error.what(), error.details);
    } catch (const machine::MachineRefused& error) {
      sendError(response, 409, error.what());
    } catch (const dispatch::DispatchError& error) {
      sendError(response, 502, std::string("the controller: ") + error.what());
    } catch (const decompose::DecomposeError& error) {
      sendError(response, 422, error.what());
    } catch (const StoreFullError& error) {
      sendError(response, 507, hidden(error));
    } catch (const StoreError& error) {
      sendError(response, 503, hidden(error));
    } catch (const std::exception& error) {
      sendError(response, 500, hidden(error));
    }
  };
  const size_t limit_bytes = options.max_upload_bytes;
  auto with_body = [wrapped, limit_bytes](const httplib::Request& request,
                                          httplib::Response& response,
                                          const httplib::ContentReader& reader) {
    // The request is httplib's own, not const; reading the body here is what httplib would do
    // before calling a plain handler.
    const int refused = readBodyWithin(reader, const_cast<httplib::Request&>(request), limit_bytes);
    if (refused == 413) return sendErrorAndClose(response, 413, tooLargeMessage(limit_bytes));
    if (refused != 0) return sendErrorAndClose(response, 400, "the request body is malformed");
    wrapped(request, response);
  };
  switch (method) {
    case Method::kGet:
      http.Get(pattern, wrapped);
      break;
    case Method::kPost:
      http.Post(pattern, with_body);
      break;
    case Method::kPut:
      http.Put(pattern, with_body);
      break;
    case Method::kDelete:
      http.Delete(pattern, wrapped);
      break;
  }
}

namespace {

/// httplib 0.11 reads a body that has neither Content-Length nor Transfer-Encoding until the
/// connection closes (RFC 9112 section 6.3: such a body is empty), and caps form-encoded
/// bodies at 8 KiB on every route (`curl --data-binary @photo.jpg` sends that type). Both are
/// set right before the body is read: an empty body, and form encoding read as the raw bytes
/// it is on every route here (none takes form fields; uploads are sniffed by their bytes).
void normalizeBodyHeaders(httplib::Request& request) {
  if (!request.has_header("Content-Length") && !request.has_header("Transfer-Encoding"))
    request.headers.emplace("Content-Length", "0");
  if (request.get_header_value("Content-Type").rfind("application/x-www-form-urlencoded", 0) == 0) {
    request.headers.erase("Content-Type");
    request.headers.emplace("Content-Type", "application/octet-stream");
  }
}

bool boundToLoopback(int fd) {
  sockaddr_storage bound{};
  socklen_t length = sizeof bound;
  if (fd < 0 || ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &length) != 0) return false;
  if (bound.ss_family == AF_INET)
    return (ntohl(reinterpret_cast<sockaddr_in*>(&bound)->sin_addr.s_addr) >> 24) == 127;
  if (bound.ss_family == AF_INET6) {
    const in6_addr& address = reinterpret_cast<sockaddr_in6*>(&bound)->sin6_addr;
    if (IN6_IS_ADDR_LOOPBACK(&address)) return true;
    return IN6_IS_ADDR_V4MAPPED(&address) && address.s6_addr[12] == 127;
  }
  return false;
}

/// The Host names a request may carry: the loopback ones, the listen address when it names
/// one interface, and --public-host's.
bool isOwnHost(const ServerOptions& options, const std::string& host_header) {
  const std::string name = hostName(host_header);
  if (name.empty()) return false;
  if (isLoopback(name)) return true;
  const std::string listen = hostName(
      options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host);
  if (name == listen && listen != "0.0.0.0" && listen != "::") return true;
  for (const std::string& allowed : options.public_hosts)
    if (name == hostName(allowed)) return true;
  return false;
}

}  // namespace

void App::Impl::addSystemRoutes() {
  http.set_payload_max_length(options.max_upload_bytes);
  http.new_task_queue = [] { return new ConnectionThreads(kMaxConnections); };
  // Answers leave in two writes; without TCP_NODELAY Nagle holds the second until the
  // client's delayed ACK (~40 ms on every kept-alive request).
  http.set_tcp_nodelay(true);
  http.set_keep_alive_max_count(1000);  // httplib's 5 makes busy clients reconnect
  // SO_REUSEADDR (a restart may bind while old connections linger in TIME_WAIT), and not
  // httplib's default SO_REUSEPORT, which lets a second server bind the same port and take
  // half the connections. The socket is kept to raise the listen backlog after bind().
  http.set_socket_options([this](socket_t fd) {
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    listen_fd = fd;
  });
  http.set_logger([](const httplib::Request& request, const httplib::Response& response) {
    // One write per line: the worker threads' lines never interleave. The client's words are
    // escaped, so that none can end the line or forge another.
    const std::string line = loggable(request.method) + " " + loggable(request.path) + " " +
                             std::to_string(response.status) + "\n";
    std::fwrite(line.data(), 1, line.size(), stderr);
  });
  http.set_exception_handler(
      [](const httplib::Request&, httplib::Response& response, std::exception_ptr) {
        sendError(response, 500, "internal error");
      });
  http.set_error_handler([this](const httplib::Request& request, httplib::Response& response) {
    if (!response.body.empty() || response.content_provider_) return;
    const std::string message = response.status == 404   ? "not found: " + request.path
                                : response.status == 413 ? tooLargeMessage(options.max_upload_bytes)
                                                         : "request failed";
    // httplib answered without reading a body it was sent (no route took it): closing is
    // the only way it is not read as requests.
    if (carriesBody(request)) return sendErrorAndClose(response, response.status, message);
    sendError(response, response.status, message);
  });
  // A request refused here has its body unread: each refusal closes the connection.
  http.set_pre_routing_handler([this](const httplib::Request& request,
                                      httplib::Response& response) {
    const auto refuse = [&](int status, const std::string& message) {
      sendErrorAndClose(response, status, message);
      return httplib::Server::HandlerResponse::Handled;
    };
    // A page that rebinds its DNS name to this address still names itself in Host.
    if (const std::string host = request.get_header_value("Host"); !isOwnHost(options, host)) {
      return refuse(421, "this server does not answer to Host " + loggable(host.substr(0, 100)) +
                             ": use its address, or start it with --public-host NAME");
    }
    // A file name ends at NUL: /index.html%00.js would serve index.html as JavaScript.
    if (request.path.find('\0') != std::string::npos) {
      return refuse(400, "a path may not hold a NUL byte (%00)");
    }
    // httplib reads bodies of POST, PUT and PATCH only (and DELETE with Content-Length): any
    // other body would be read as the next request. No route here takes one.
    const bool takes_body =
        request.method == "POST" || request.method == "PUT" || request.method == "PATCH";
    if (!takes_body && carriesBody(request))
      return refuse(400, request.method + " takes no body here");
    const bool mutating = takes_body || request.method == "DELETE";
    if (!mutating) return httplib::Server::HandlerResponse::Unhandled;
    // Runs before httplib reads the body, on the request it goes on with.
    normalizeBodyHeaders(const_cast<httplib::Request&>(request));
    // Refused before it is read (httplib would read and drop all of it first).
    if (request.get_header_value<uint64_t>("Content-Length") > options.max_upload_bytes)
      return refuse(413, tooLargeMessage(options.max_upload_bytes));
    if (options.no_auth) {
      // Without a token any page a browser shows could post here; browsers name the page's
      // origin on every POST, PUT and DELETE, so a foreign one is refused.
      const std::string origin = request.get_header_value("Origin");
      if (!origin.empty() && !isOwnOrigin(origin, request.get_header_value("Host"))) {
        return refuse(
            403, "cross-origin request refused: Origin " + origin.substr(0, 200) +
                     " is not this server (--no-auth accepts changes from its own pages only)");
      }
      return httplib::Server::HandlerResponse::Unhandled;
    }
    const std::string header = request.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (header.rfind(prefix, 0) != 0 || !constantTimeEqual(header.substr(prefix.size()), token)) {
      return refuse(401, "this route needs the token: Authorization: Bearer TOKEN");
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  guard(Method::kGet, "/api/health", [](const httplib::Request&, httplib::Response& response) {
    sendJson(response, {{"ok", true}, {"version", SHUFA_VERSION}});
  });
  guard(Method::kPost, "/api/stop", [this](const httplib::Request&, httplib::Response& response) {
    sendJson(response, {{"stopped", runner->stopAll()}});
  });
}

App::App(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
App::~App() { stop(); }

int App::bind() {
  const auto& o = impl_->options;
  int port = o.port;
  if (o.port == 0) {
    port = impl_->http.bind_to_any_port(o.host);
    if (port <= 0) throw std::runtime_error("cannot bind " + o.host);
  } else if (!impl_->http.bind_to_port(o.host, o.port)) {
    throw std::runtime_error("cannot bind " + o.host + ":" + std::to_string(o.port) +
                             " (in use by another process?)");
  }
  // httplib 0.11 listens with a backlog of 5 (compiled into Debian's libcpp-httplib), which
  // drops SYNs when many clients reconnect at once; listen() again on a listening socket
  // only changes its backlog (Linux).
  int accepting = 0;
  socklen_t length = sizeof accepting;
  if (impl_->listen_fd >= 0 &&
      ::getsockopt(impl_->listen_fd, SOL_SOCKET, SO_ACCEPTCONN, &accepting, &length) == 0 &&
      accepting) {
    ::listen(impl_->listen_fd, kListenBacklog);
  }
  // --no-auth trusts loopback: the address really bound must be one, whatever the name.
  if (o.no_auth && !boundToLoopback(impl_->listen_fd)) {
    impl_->http.stop();
    throw std::runtime_error("--no-auth is allowed only on loopback, and " + o.host +
                             " bound a public address");
  }
  return port;
}

void App::listen() { impl_->http.listen_after_bind(); }
void App::stop() {
  if (impl_) impl_->http.stop();
}
const std::string& App::token() const { return impl_->token; }
bool App::tokenCreated() const { return impl_->token_created; }
std::string App::controllerUrl() const { return impl_->runner->controllerUrl(); }

}  // namespace shufa::server
