// The arm controller: which one jobs go to, and a connection test.
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <thread>

#include "control/kinematics.hpp"
#include "dispatch/dispatch.hpp"
#include "machine/machine.hpp"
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

json machineStatusJson(const machine::MachineStatus& status) {
  json body = {{"state", std::string(dispatch::toString(status.state))},
               {"joints_deg", status.joints_deg},
               {"machine_deg", status.machine_deg},
               {"work_offset_deg", status.work_offset_deg},
               {"pose_source", status.pose_source},
               {"pen_down", status.pen_down},
               {"range_problem", status.range_problem}};
  if (!status.joints_deg.empty())
    body["tip"] = {{"u_mm", status.tip.board_mm.x},
                   {"v_mm", status.tip.board_mm.y},
                   {"height_mm", status.tip.height_mm}};
  return body;
}

std::vector<double> jointsField(const json& body, const char* key, size_t joints) {
  const json& value = body.at(key);
  if (!value.is_array() || value.size() != joints)
    throw HttpError(400, std::string("\"") + key + "\" is an array of " + std::to_string(joints) +
                             " numbers (degrees)");
  std::vector<double> values;
  for (const auto& number : value) {
    if (!number.is_number() || !std::isfinite(number.get<double>()))
      throw HttpError(400, std::string("\"") + key + "\" holds finite numbers (degrees)");
    values.push_back(number.get<double>());
  }
  return values;
}

// Raw console lines may read and set, never move: motion goes through jog, park and jobs,
// which are checked against the arm first.
void requireConsoleLine(const std::string& line) {
  if (line.empty() || line.size() > 80) throw HttpError(400, "\"line\" holds 1 to 80 characters");
  for (const char c : line)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f || c == '?' ||
        c == '!' || c == '~')
      throw HttpError(400, "\"line\" is one line of printable ASCII without ? ! ~");
  std::string upper = line;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  // Reports, unlock, check mode, and settings `$N=V` by number; not jogs, homing, or the
  // startup blocks (`$N0=G1 ...` runs unchecked G-code at every reset) and restores.
  const bool report = upper == "$" || upper == "$$" || upper == "$#" || upper == "$G" ||
                      upper == "$I" || upper == "$N" || upper == "$X" || upper == "$C";
  const size_t equals = upper.find('=');
  const bool setting = upper.size() > 2 && equals != std::string::npos && equals > 1 &&
                       upper.find_first_not_of("0123456789", 1) == equals;
  if (!report && !setting)
    throw HttpError(400,
                    "the console sends $ commands ($$, $#, $G, $I, $N, $X, $C, $N=V by "
                    "number); motion goes through jog, home, park and jobs, which are checked "
                    "against the arm");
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
          store.setSetting("controller_pose", "null");  // another controller, nothing declared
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
  // Machine control (docs/api.md "Machine"): each runs on a connection of its own while no
  // job holds the controller (409 otherwise; STOP always goes through).
  const auto armOf = [this](const json& body) {
    const std::string name = stringField(body, "arm", "paper-4dof");
    const fs::path file = armFile(name);
    if (file.empty()) throw HttpError(404, "no arm " + name);
    return control::readArm(file.string());
  };
  const auto exclusive = [this](const control::Arm& arm,
                                const std::function<void(machine::Machine&)>& operation) {
    std::string why;
    if (!runner->exclusive(arm, operation, &why)) throw HttpError(409, why + ": only STOP now");
  };
  // Where shufa's belief about the pose came from, beyond what the controller reports.
  const auto remember = [this](const std::string& how, const std::vector<double>& joints_deg) {
    store.setSetting(
        "controller_pose",
        json{{"how", how}, {"joints_deg", joints_deg}, {"at", detail::utcNow()}}.dump());
  };
  const auto statusBody = [this, describe](const machine::MachineStatus& status) {
    json body = describe();
    body["busy"] = false;  // this request holds the controller: no job does
    body.update(machineStatusJson(status));
    const auto declared = store.setting("controller_pose");
    body["declared"] = declared ? json::parse(*declared) : json(nullptr);
    return body;
  };
  guard(Method::kGet, "/api/controller/status",
        [this, armOf, describe, statusBody](const httplib::Request& request,
                                            httplib::Response& response) {
          const control::Arm arm = armOf(json{{"arm", request.get_param_value("arm").empty()
                                                          ? "paper-4dof"
                                                          : request.get_param_value("arm")}});
          json body;
          std::string why;
          const bool free = runner->exclusive(
              arm, [&](machine::Machine& m) { body = statusBody(m.status()); }, &why);
          if (!free) {
            // A job holds the connection: what it last heard.
            body = describe();
            if (const auto current = runner->current()) {
              body["job"] = {{"id", current->first},
                             {"state", current->second.state},
                             {"progress", current->second.progress},
                             {"position_deg", current->second.position_deg}};
              body.update(runJson(current->second));
            }
          }
          sendJson(response, body);
        });
  guard(Method::kPost, "/api/controller/set-pose",
        [armOf, exclusive, remember, statusBody](const httplib::Request& request,
                                                 httplib::Response& response) {
          const json body = parseBody(request);
          const control::Arm arm = armOf(body);
          const bool home = body.value("home", false);
          if (home == body.contains("joints_deg"))
            throw HttpError(400, "set-pose takes {\"home\": true} or {\"joints_deg\": [...]}");
          const std::vector<double> pose = home
                                               ? machine::toDegrees(arm.home_rad)
                                               : jointsField(body, "joints_deg", arm.joints.size());
          json answer;
          exclusive(arm, [&](machine::Machine& m) {
            m.setPose(pose);
            remember("set-pose", pose);
            answer = statusBody(m.status());
          });
          sendJson(response, answer);
        });
  guard(
      Method::kPost, "/api/controller/configure",
      [armOf, exclusive, statusBody](const httplib::Request& request, httplib::Response& response) {
        const control::Arm arm = armOf(parseBody(request));
        json changes = json::array(), status;
        exclusive(arm, [&](machine::Machine& m) {
          for (const auto& change : m.configure())
            changes.push_back({{"key", change.key},
                               {"old", change.old_value ? json(*change.old_value) : json()},
                               {"new", change.new_value}});
          status = statusBody(m.status());
        });
        sendJson(response, {{"changes", changes}, {"status", status}});
      });
  guard(Method::kPost, "/api/controller/home",
        [armOf, exclusive, remember, statusBody](const httplib::Request& request,
                                                 httplib::Response& response) {
          const control::Arm arm = armOf(parseBody(request));
          json answer;
          exclusive(arm, [&](machine::Machine& m) {
            m.home();
            remember("home", machine::toDegrees(arm.home_rad));
            answer = statusBody(m.status());
          });
          sendJson(response, answer);
        });
  guard(
      Method::kPost, "/api/controller/unlock",
      [armOf, exclusive, statusBody](const httplib::Request& request, httplib::Response& response) {
        const control::Arm arm = armOf(parseBody(request));
        json answer;
        exclusive(arm, [&](machine::Machine& m) {
          const std::string warning = m.unlock();
          answer = {{"warning", warning}, {"status", statusBody(m.status())}};
        });
        sendJson(response, answer);
      });
  guard(
      Method::kPost, "/api/controller/jog",
      [armOf, exclusive, statusBody](const httplib::Request& request, httplib::Response& response) {
        const json body = parseBody(request);
        const control::Arm arm = armOf(body);
        const bool cancel = body.value("cancel", false);
        const bool by_joint = body.contains("joint");
        if (!cancel && by_joint == body.contains("board_mm"))
          throw HttpError(400,
                          "jog takes {\"joint\": N, \"by_deg\": D}, {\"board_mm\": [du, "
                          "dv, dh]} or {\"cancel\": true}");
        const bool wait = body.value("wait", false);
        json answer;
        exclusive(arm, [&](machine::Machine& m) {
          if (cancel) {
            m.cancelJog();
          } else if (by_joint) {
            const int joint = static_cast<int>(
                numberField(body, "joint", 0, 1, static_cast<double>(arm.joints.size())));
            const double by_deg = numberField(body, "by_deg", 0, -360, 360);
            m.jogTo(m.jointJogTarget(joint - 1, by_deg, body.value("clamp", false)), 0.25, wait);
          } else {
            const auto steps = jointsField(body, "board_mm", 3);
            m.jogTo(m.boardJogTarget(steps[0], steps[1], steps[2]), 0.25, wait);
          }
          answer = statusBody(m.status());
        });
        sendJson(response, answer);
      });
  guard(Method::kPost, "/api/controller/console",
        [armOf, exclusive](const httplib::Request& request, httplib::Response& response) {
          const json body = parseBody(request);
          const std::string line = stringField(body, "line", "");
          requireConsoleLine(line);
          json answer;
          exclusive(armOf(body), [&](machine::Machine& m) {
            const dispatch::CommandAnswer reply = m.streamer().command(line);
            answer = {{"line", line},
                      {"lines", reply.lines},
                      {"final", reply.final.text},
                      {"ok", reply.ok()},
                      {"meaning", dispatch::describeResponse(reply.final)}};
          });
          sendJson(response, answer);
        });
  // Lift and park streams like a job (STOP stops it); its progress is the controller's.
  guard(Method::kPost, "/api/controller/park",
        [this, armOf](const httplib::Request& request, httplib::Response& response) {
          const control::Arm arm = armOf(parseBody(request));
          const std::string id = "park-" + std::to_string(++park_count_);
          std::string why;
          auto note = std::make_shared<std::string>();
          const bool started = runner->start(
              id, arm, [note](machine::Machine& m) { return m.parkLines(note.get()); }, &why);
          if (!started) throw HttpError(409, why);
          json body = {{"id", id}};
          if (const auto status = runner->status(id)) {
            body["state"] = status->state;
            body.update(runJson(*status));
          }
          sendJson(response, body, 202);
        });
}

}  // namespace shufa::server
