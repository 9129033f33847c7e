// The arm controller: which one jobs go to, and a connection test.
#include <chrono>

#include "dispatch/dispatch.hpp"

#include "app_impl.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;

json positionJson(const std::vector<double>& position) { return json(position); }

}  // namespace

void App::Impl::addControllerRoutes() {
  const auto builtinUrl = [this] { return "tcp://127.0.0.1:" + std::to_string(simulator->port()); };
  const auto describe = [this, builtinUrl] {
    const std::string url = runner->controllerUrl();
    json body = {{"url", url}, {"builtin", url == builtinUrl()}, {"busy", runner->busy()}};
    if (url == builtinUrl()) {
      const auto position = simulator->position_deg();
      body["position_deg"] = std::vector<double>(position.begin(), position.end());
    }
    return body;
  };
  guard(Method::kGet, "/api/controller",
        [describe](const httplib::Request&, httplib::Response& response) {
          sendJson(response, describe());
        });
  guard(Method::kPut, "/api/controller",
        [this, describe, builtinUrl](const httplib::Request& request, httplib::Response& response) {
          const json body = parseBody(request);
          const std::string given = stringField(body, "url", "");
          if (given.empty())
            throw HttpError(400,
                            "\"url\" is required: tcp://HOST:PORT, serial:///dev/... or builtin");
          const bool builtin = given == "builtin";
          const std::string url = builtin ? builtinUrl() : given;
          if (!builtin) {
            try {
              dispatch::parseTransportUrl(url);
            } catch (const std::exception& error) {
              throw HttpError(400, error.what());
            }
          }
          std::string why;
          if (!runner->setControllerUrl(url, &why)) throw HttpError(409, why);
          store.setSetting("controller_url", builtin ? "builtin" : url);
          sendJson(response, describe());
        });
  guard(Method::kPost, "/api/controller/test",
        [this](const httplib::Request&, httplib::Response& response) {
          if (runner->busy()) throw HttpError(409, "a job is running on the controller");
          const std::string url = runner->controllerUrl();
          const auto start = std::chrono::steady_clock::now();
          try {
            dispatch::StreamerParams params;
            params.timeout_s = 3;
            dispatch::Streamer streamer(dispatch::openTransport(url, 3), params);
            const dispatch::ControllerInfo info = streamer.connect();
            const double latency_ms =
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                    .count();
            sendJson(response, {{"ok", true},
                                {"url", url},
                                {"build", info.build.version},
                                {"firmware", info.build.firmware},
                                {"rx_buffer", info.rx_buffer_bytes},
                                {"state", std::string(dispatch::toString(info.status.state))},
                                {"position_deg", positionJson(info.status.machine_pos)},
                                {"latency_ms", std::round(latency_ms * 10) / 10}});
          } catch (const std::exception& error) {
            sendJson(response, {{"ok", false}, {"url", url}, {"error", error.what()}});
          }
        });
}

}  // namespace shufa::server
