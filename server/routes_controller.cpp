// The arm controller: which one jobs go to, and a connection test.
#include <chrono>
#include <fstream>
#include <numbers>
#include <set>
#include <thread>

#include "control/kinematics.hpp"
#include "dispatch/dispatch.hpp"
#include "storage/files.hpp"
#include "style/style.hpp"

#include "app_impl.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;

namespace fs = std::filesystem;

constexpr int kMaxArms = 64;
constexpr size_t kMaxUrlBytes = 512;

json positionJson(const std::vector<double>& position) { return json(position); }

int countArmFiles(const fs::path& dir) {
  if (!fs::is_directory(dir)) return 0;
  int count = 0;
  for (const auto& entry : fs::directory_iterator(dir))
    count += entry.path().extension() == ".json" && entry.path().filename().string()[0] != '.';
  return count;
}

json armJson(const std::string& name, const control::Arm& arm, bool builtin) {
  json curve = json::array();
  for (const auto& [width, depth] : arm.pen.width_to_depth_mm) curve.push_back({width, depth});
  json limits = json::array();
  for (const auto& joint : arm.joints)
    limits.push_back(
        {joint.min_rad * 180 / std::numbers::pi, joint.max_rad * 180 / std::numbers::pi});
  return {{"name", name},
          {"description", arm.description},
          {"builtin", builtin},
          {"joints", arm.joints.size()},
          {"limits_deg", limits},
          {"pen",
           {{"lift_mm", arm.pen.lift_mm},
            {"depth_mm", arm.pen.depth_mm},
            {"max_depth_mm", arm.pen.max_depth_mm},
            {"width_to_depth_mm", curve}}}};
}

}  // namespace

void App::Impl::addControllerRoutes() {
  guard(Method::kGet, "/api/arms", [this](const httplib::Request&, httplib::Response& response) {
    json list = json::array();
    std::set<std::string> seen;
    for (const fs::path& dir : {armsDir(), builtinArmsDir()}) {
      if (!fs::is_directory(dir)) continue;
      for (const auto& entry : fs::directory_iterator(dir)) {
        const std::string name = entry.path().stem().string();
        if (entry.path().extension() != ".json" || !seen.insert(name).second) continue;
        try {
          list.push_back(
              armJson(name, control::readArm(entry.path().string()), dir == builtinArmsDir()));
        } catch (const std::exception&) {
          continue;  // a broken file does not hide the others
        }
      }
    }
    sendJson(response, {{"arms", list}});
  });
  guard(Method::kGet, "/api/arms/([A-Za-z0-9_-]{1,64})",
        [this](const httplib::Request& request, httplib::Response& response) {
          const fs::path file = armFile(request.matches[1]);
          if (file.empty()) throw HttpError(404, "no arm " + std::string(request.matches[1]));
          sendJson(response, json::parse(readFileBytes(file)));
        });
  // An arm file of one's own (docs/api.md "Styles, arms, controller"), checked as the planner reads
  // it before it is kept.
  guard(Method::kPost, "/api/arms",
        [this](const httplib::Request& request, httplib::Response& response) {
          const json body = parseBody(request);
          const std::string name = stringField(body, "name", "");
          if (!style::isValidStyleName(name))
            throw HttpError(400, "\"name\" must be a plain name (letters, digits, - and _)");
          if (fs::exists(builtinArmsDir() / (name + ".json")))
            throw HttpError(409, "\"" + name + "\" is a built-in arm: choose another name");
          // Every arm file is read for GET /api/arms: their number is bounded.
          if (!fs::exists(armsDir() / (name + ".json")) && countArmFiles(armsDir()) >= kMaxArms)
            throw HttpError(409, "at most " + std::to_string(kMaxArms) +
                                     " arm files of one's own: delete one first");
          detail::createDirectoriesDurably(armsDir());
          const fs::path target = armsDir() / (name + ".json");
          // Unique, so that two uploads of one name never share a half-written file.
          const fs::path temporary =
              armsDir() /
              ("." + name + "." +
               std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id())) + "." +
               std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()) +
               ".json.tmp");
          const std::string text = body.dump(2) + "\n";
          detail::writeFileDurably(temporary, text.data(), text.size());
          control::Arm arm;
          try {
            arm = control::readArm(temporary.string());
            if (arm.joints.size() > 6)
              throw std::runtime_error(temporary.string() + ": " +
                                       std::to_string(arm.joints.size()) +
                                       " joints; G-code carries at most 6 (X Y Z A B C)");
          } catch (const std::exception& error) {
            fs::remove(temporary);
            std::string message = error.what();
            // Name the arm, not the temporary file.
            if (message.rfind(temporary.string(), 0) == 0)
              message = name + message.substr(temporary.string().size());
            throw HttpError(400, message);
          }
          fs::rename(temporary, target);
          detail::syncDirectory(armsDir());
          sendJson(response, armJson(name, arm, false), 201);
        });
  guard(Method::kDelete, "/api/arms/([A-Za-z0-9_-]{1,64})",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string name = request.matches[1];
          if (fs::exists(builtinArmsDir() / (name + ".json")))
            throw HttpError(409, "built-in arms cannot be deleted");
          if (!fs::remove(armsDir() / (name + ".json"))) throw HttpError(404, "no arm " + name);
          detail::syncDirectory(armsDir());
          sendJson(response, {{"deleted", name}});
        });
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
          if (given.size() > kMaxUrlBytes)
            throw HttpError(400, "\"url\" is at most " + std::to_string(kMaxUrlBytes) + " bytes");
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
