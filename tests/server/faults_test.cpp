// Faults met through the server's own routes, over real HTTP, with a real arm simulator over
// TCP as the controller: the controller answering error:N or ALARM, stalling, dropping the
// connection or dying mid-job; two clients dispatching at once; a job that ends at once;
// concurrent model activations; foreign pages driving a --no-auth server; the token on
// every mutating route. docs/reliability.md lists what each shows.
#include <barrier>
#include <numbers>
#include <regex>
#include <set>

#include "armsim/simulator.hpp"
#include "control/kinematics.hpp"
#include "http_util.hpp"
#include "server/running_server.hpp"
#include "storage/store.hpp"

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test_support::kYongPng;
using test_support::readFile;
using test_support::RunningServer;
using test_support::ServerTest;
using namespace std::chrono_literals;

/// A simulator with a 128-byte receive buffer (grbl's own), so that little is in flight.
std::unique_ptr<armsim::Simulator> startController(double time_scale,
                                                   control::Arm arm = control::Arm()) {
  armsim::SimulatorOptions options;
  options.time_scale = time_scale;
  options.rx_buffer_bytes = 128;
  options.planner_blocks = 15;
  options.arm = std::move(arm);
  options.power_on = "home";
  options.settings = "arm";
  auto sim = std::make_unique<armsim::Simulator>(options);
  sim->start();
  return sim;
}

std::string urlOf(const armsim::Simulator& sim) {
  return "tcp://127.0.0.1:" + std::to_string(sim.port());
}

/// The G-code the server stored for a job (the API leaves it out of the job's JSON).
std::vector<std::string> storedGcode(const fs::path& data_dir, const std::string& job) {
  Store store(data_dir);
  return json::parse(store.job(job)->plan_json)["gcode"].get<std::vector<std::string>>();
}

/// The program lines the controller received, in order: realtime bytes (?, !, ~, reset) and
/// system commands ($I and the like) left out.
std::vector<std::string> receivedProgram(const armsim::Simulator& sim) {
  std::vector<std::string> lines;
  std::string line;
  for (const char c : sim.received()) {
    if (c == '?' || c == '!' || c == '~' || c == '\x18' || static_cast<unsigned char>(c) >= 0x80)
      continue;
    if (c == '\r') continue;
    if (c != '\n') {
      line += c;
      continue;
    }
    if (!line.empty() && line[0] != '$') lines.push_back(line);
    line.clear();
  }
  return lines;
}

/// Bytes lines[from..to) take on the wire, newlines included.
int wireBytes(const std::vector<std::string>& lines, long from, long to) {
  int bytes = 0;
  for (long i = std::max(0L, from); i < to; ++i) bytes += static_cast<int>(lines[i].size()) + 1;
  return bytes;
}

json waitForState(RunningServer& server, const std::string& job,
                  const std::set<std::string>& states, double seconds = 60) {
  json status;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    status = server.get("/api/jobs/" + job);
    if (states.count(status.value("state", ""))) return status;
    std::this_thread::sleep_for(20ms);
  }
  return status;
}

json waitForAcked(RunningServer& server, const std::string& job, long lines) {
  json status;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < deadline) {
    status = server.get("/api/jobs/" + job);
    if (status.value("last_acked_line", -1L) >= lines || status.value("state", "") != "running")
      return status;
    std::this_thread::sleep_for(10ms);
  }
  return status;
}

/// What every fault must leave: the job ended failed with a reason, in the store and the
/// live status alike, and the controller received the job's lines in order up to where it
/// stopped, with no more in flight beyond the last acknowledged line than its buffer holds.
void expectStoppedConsistently(RunningServer& server, const fs::path& data_dir,
                               const std::string& job, const armsim::Simulator& sim,
                               const std::string& reason) {
  const json status = waitForState(server, job, {"done", "failed", "cancelled"});
  ASSERT_EQ(status["state"], "failed") << status;
  EXPECT_NE(status["error"].get<std::string>().find(reason), std::string::npos) << status;
  // The stored row says the same as the live status (GET answers from the runner).
  Store store(data_dir);
  const auto row = store.job(job);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->state, JobState::kFailed);
  EXPECT_EQ(row->error, status["error"]);
  EXPECT_EQ(row->last_acked_line, status["last_acked_line"]);

  const auto gcode = storedGcode(data_dir, job);
  const auto received = receivedProgram(sim);
  ASSERT_LE(received.size(), gcode.size());
  for (size_t i = 0; i < received.size(); ++i) ASSERT_EQ(received[i], gcode[i]) << "line " << i;
  const long acked = status["last_acked_line"];
  EXPECT_LT(acked, static_cast<long>(received.size()));
  EXPECT_LT(received.size(), gcode.size()) << "the whole job went out";
  // Beyond the last ok only what fits the 128-byte buffer was ever sent.
  EXPECT_LE(wireBytes(received, acked + 1, static_cast<long>(received.size())), 127);
  // Nothing more goes out once the job has ended.
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(receivedProgram(sim).size(), received.size());
}

/// Plans a job for the character on the default arm and style.
std::string planJob(RunningServer& server, const std::string& character) {
  return server.post("/api/jobs", {{"character", character}}, 201)["id"];
}

/// After a fault the arm stands where it stopped (perhaps with the pen on the board), still
/// runs what its planner holds, or is in Alarm: a new job on it runs, or is refused before
/// its first line with the reason (409 at once, or failed when the controller answered
/// only to the job), sending nothing.
void expectNextJobSafe(RunningServer& server, const std::string& character,
                       const armsim::Simulator& sim) {
  const size_t sent_before = receivedProgram(sim).size();
  const std::string next = planJob(server, character);
  auto dispatched = server.client().Post(("/api/jobs/" + next + "/dispatch").c_str(), server.auth(),
                                         "{}", "application/json");
  ASSERT_TRUE(dispatched);
  if (dispatched->status == 409) {
    const json refused = json::parse(dispatched->body);
    const std::string why = refused["error"];
    EXPECT_TRUE(why.find("nothing sent: the first move") != std::string::npos ||
                why.find("is in Alarm") != std::string::npos ||
                why.find("a job starts from Idle") != std::string::npos)
        << why;
    EXPECT_TRUE(refused.contains("remedy")) << refused;
    EXPECT_EQ(receivedProgram(sim).size(), sent_before);
    return;
  }
  ASSERT_EQ(dispatched->status, 202) << dispatched->body;
  const json end = waitForState(server, next, {"done", "failed", "cancelled"}, 120);
  if (end["state"] == "done") return;
  EXPECT_EQ(end["state"], "failed") << end;
  const std::string why = end["error"];
  EXPECT_TRUE(why.find("nothing sent: the first move") != std::string::npos ||
              why.find("is in Alarm") != std::string::npos ||
              why.find("a job starts from Idle") != std::string::npos)
      << why;
  EXPECT_EQ(end["last_acked_line"], -1);
  EXPECT_EQ(receivedProgram(sim).size(), sent_before);
}

/// The fault left nothing wedged in the server: a job on a fresh controller runs to the end.
void expectNextJobDoneOnAFreshController(RunningServer& server, const std::string& character) {
  auto fresh = startController(0);
  server.put("/api/controller", {{"url", urlOf(*fresh)}}, 200);
  const std::string next = planJob(server, character);
  server.post("/api/jobs/" + next + "/dispatch", json::object(), 202);
  const json done = waitForState(server, next, {"done", "failed", "cancelled"}, 120);
  EXPECT_EQ(done["state"], "done") << done["error"];
}

TEST_F(ServerTest, ControllerAnsweringAnErrorMidJobFailsItAtThatLine) {
  auto sim = startController(0);
  RunningServer server(data_dir_);
  server.put("/api/controller", {{"url", urlOf(*sim)}}, 200);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = planJob(server, character);
  const auto gcode = storedGcode(data_dir_, job);
  ASSERT_GT(gcode.size(), 40u);
  const long bad = static_cast<long>(gcode.size()) / 2;
  sim->injectErrorOn(gcode[static_cast<size_t>(bad)], 33);
  server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  expectStoppedConsistently(server, data_dir_, job, *sim, "error:33");
  const json status = server.get("/api/jobs/" + job);
  EXPECT_EQ(status["last_acked_line"], bad - 1);
  ASSERT_GT(sim->injectedLine(), 0);
  for (const auto& move : sim->log())
    EXPECT_NE(move.line, sim->injectedLine()) << "the refused line moved";
  expectNextJobSafe(server, character, *sim);
  expectNextJobDoneOnAFreshController(server, character);
}

TEST_F(ServerTest, ControllerAlarmMidJobFailsItAndTheNextJobIsToldWhy) {
  // The controller's soft limits are tighter than the arm file the job was planned with:
  // halfway through its swing, the base joint passes the controller's limit.
  control::Arm tight = control::readArm(control::defaultArmPath());
  RunningServer server(data_dir_);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = planJob(server, character);
  const auto gcode = storedGcode(data_dir_, job);
  std::vector<double> x_deg;
  for (const auto& line : gcode) {
    const size_t at = line.find(" X");
    if (line.rfind("G1", 0) == 0 && at != std::string::npos)
      x_deg.push_back(std::stod(line.substr(at + 2)));
  }
  ASSERT_GT(x_deg.size(), 20u);
  const double first = x_deg.front();
  const double high = *std::max_element(x_deg.begin(), x_deg.end());
  const double low = *std::min_element(x_deg.begin(), x_deg.end());
  // A limit on the side the joint swings furthest, past the first move (so that the job
  // starts) and short of the furthest point (so that it stops partway).
  const bool cap_max = high - first >= first - low;
  ASSERT_GT(cap_max ? high - first : first - low, 1.0) << "the base joint must swing";
  const double limit_deg = cap_max ? first + 0.6 * (high - first) : first - 0.6 * (first - low);
  (cap_max ? tight.joints[0].max_rad : tight.joints[0].min_rad) =
      limit_deg * std::numbers::pi / 180;
  auto sim = startController(0, tight);
  server.put("/api/controller", {{"url", urlOf(*sim)}}, 200);
  server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  expectStoppedConsistently(server, data_dir_, job, *sim, "ALARM:2");
  for (const auto& move : sim->log()) {
    if (cap_max) {
      EXPECT_LE(move.joints_deg[0], limit_deg + 1e-6);
    } else {
      EXPECT_GE(move.joints_deg[0], limit_deg - 1e-6);
    }
  }

  // The controller stays in Alarm: the next job is refused at once, sends nothing, says why
  // and what to do, and stays planned.
  const std::string next = planJob(server, character);
  const size_t sent_before = receivedProgram(*sim).size();
  const json refused = server.post("/api/jobs/" + next + "/dispatch", json::object(), 409);
  EXPECT_NE(refused["error"].get<std::string>().find("is in Alarm"), std::string::npos) << refused;
  EXPECT_EQ(refused["remedy"], "unlock");
  EXPECT_EQ(server.get("/api/jobs/" + next)["state"], "planned");
  EXPECT_EQ(receivedProgram(*sim).size(), sent_before);
  expectNextJobDoneOnAFreshController(server, character);
}

TEST_F(ServerTest, ControllerStallingMidJobTimesTheJobOut) {
  auto sim = startController(0.5);
  RunningServer server(data_dir_);
  server.put("/api/controller", {{"url", urlOf(*sim)}}, 200);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = planJob(server, character);
  server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  ASSERT_EQ(waitForAcked(server, job, 3)["state"], "running");
  sim->setStalled(true);  // socket open, nothing read, nothing answered
  expectStoppedConsistently(server, data_dir_, job, *sim, "no byte");
  sim->setStalled(false);
  expectNextJobSafe(server, character, *sim);
  expectNextJobDoneOnAFreshController(server, character);
}

TEST_F(ServerTest, ControllerDroppingOrDyingMidJobFailsTheJobAndAnotherCanStart) {
  auto sim = startController(0.5);
  RunningServer server(data_dir_);
  server.put("/api/controller", {{"url", urlOf(*sim)}}, 200);
  const std::string character = server.upload(kYongPng)["id"];
  // The connection drops (a cable, a USB reset).
  const std::string dropped = planJob(server, character);
  server.post("/api/jobs/" + dropped + "/dispatch", json::object(), 202);
  ASSERT_EQ(waitForAcked(server, dropped, 3)["state"], "running");
  sim->dropClient();
  expectStoppedConsistently(server, data_dir_, dropped, *sim, "connection");

  expectNextJobSafe(server, character, *sim);

  // The controller dies: its process gone, the port closed.
  sim = startController(0.5);
  server.put("/api/controller", {{"url", urlOf(*sim)}}, 200);
  const std::string killed = planJob(server, character);
  server.post("/api/jobs/" + killed + "/dispatch", json::object(), 202);
  ASSERT_EQ(waitForAcked(server, killed, 3)["state"], "running");
  sim.reset();
  const json status = waitForState(server, killed, {"done", "failed", "cancelled"});
  EXPECT_EQ(status["state"], "failed") << status;
  EXPECT_FALSE(status["error"].get<std::string>().empty());
  EXPECT_EQ(Store(data_dir_).job(killed)->state, JobState::kFailed);

  // Dispatching to it now fails the job at once, with the reason; a new controller works.
  const std::string unreachable = planJob(server, character);
  server.post("/api/jobs/" + unreachable + "/dispatch", json::object(), 202);
  const json refused = waitForState(server, unreachable, {"done", "failed", "cancelled"});
  EXPECT_EQ(refused["state"], "failed");
  EXPECT_EQ(refused["last_acked_line"], -1);
  expectNextJobDoneOnAFreshController(server, character);
}

TEST_F(ServerTest, TwoClientsDispatchingAtOnceOneWinsTheOtherIsTold) {
  RunningServer server(data_dir_, 1);  // real time: the winner's job runs for seconds
  const std::string character = server.upload(kYongPng)["id"];
  for (const bool same_job : {false, true}) {
    SCOPED_TRACE(same_job ? "one job from two clients" : "two jobs");
    const std::string a = planJob(server, character);
    const std::string b = same_job ? a : planJob(server, character);
    std::barrier start(2);
    std::vector<std::pair<int, std::string>> results(2);  // status and body of each
    const auto dispatch = [&](int client, const std::string& job) {
      httplib::Client http("127.0.0.1", server.port());
      http.set_read_timeout(30, 0);
      start.arrive_and_wait();
      auto result = http.Post(("/api/jobs/" + job + "/dispatch").c_str(), server.auth(), "{}",
                              "application/json");
      if (result) results[client] = {result->status, result->body};
    };
    std::thread first(dispatch, 0, a), second(dispatch, 1, b);
    first.join();
    second.join();
    const int won = (results[0].first == 202) + (results[1].first == 202);
    const int told = (results[0].first == 409) + (results[1].first == 409);
    ASSERT_EQ(won, 1) << results[0].second << " / " << results[1].second;
    ASSERT_EQ(told, 1);
    const auto& loser = results[0].first == 409 ? results[0] : results[1];
    const std::string why = json::parse(loser.second)["error"];
    const std::string winner = results[0].first == 202 ? a : b;
    EXPECT_TRUE(why.find("busy with job " + winner) != std::string::npos ||
                (same_job && why.find("is running, not planned") != std::string::npos))
        << why;
    // Only the winner runs; the loser's job is still planned and can be dispatched later.
    EXPECT_EQ(server.get("/api/jobs/" + winner)["state"], "running");
    if (!same_job) {
      EXPECT_EQ(server.get("/api/jobs/" + (winner == a ? b : a))["state"], "planned");
    }
    server.post("/api/jobs/" + winner + "/cancel", json::object(), 200);
    EXPECT_EQ(waitForState(server, winner, {"cancelled", "failed", "done"})["state"], "cancelled");
  }
}

TEST_F(ServerTest, AJobThatEndsAtOnceIsNeverLeftRunning) {
  // A controller that refuses connections ends each job within microseconds of its start:
  // the stored state must be the end, never a "running" written after it.
  int port = 0;
  {
    auto sim = startController(0);
    port = sim->port();
  }  // closed: connections to it are refused
  RunningServer server(data_dir_);
  server.put("/api/controller", {{"url", "tcp://127.0.0.1:" + std::to_string(port)}}, 200);
  const std::string character = server.upload(kYongPng)["id"];
  std::vector<std::string> jobs;
  for (int i = 0; i < 12; ++i) {
    jobs.push_back(planJob(server, character));
    server.post("/api/jobs/" + jobs.back() + "/dispatch", json::object(), 202);
    EXPECT_EQ(waitForState(server, jobs.back(), {"failed", "done", "cancelled"})["state"],
              "failed");
  }
  Store store(data_dir_);
  for (const auto& job : jobs) {
    EXPECT_EQ(store.job(job)->state, JobState::kFailed) << job;
    EXPECT_FALSE(store.job(job)->error.empty()) << job;
  }
}

TEST_F(ServerTest, ConcurrentActivationsLeaveTheStoredSettingInAgreement) {
  std::vector<std::string> models = {"default"};
  std::string active;
  {
    RunningServer server(data_dir_);
    const std::string character = server.upload(kYongPng)["id"];
    server.put("/api/characters/" + character + "/strokes/0/label", {{"type", "横"}}, 200);
    server.put("/api/characters/" + character + "/strokes/1/label", {{"type", "竖"}}, 200);
    for (int i = 0; i < 2; ++i) {
      const std::string id =
          server.post("/api/models", {{"base", "none"}, {"folds", 0}}, 202)["id"];
      json model = json::object();
      for (int tries = 0; tries < 600 && model.value("state", "") != "done"; ++tries) {
        std::this_thread::sleep_for(50ms);
        model = server.get("/api/models/" + id);
      }
      ASSERT_EQ(model["state"], "done") << model;
      models.push_back(id);
    }
    // Eight clients switch among the three models as fast as they can.
    std::vector<std::thread> clients;
    for (int c = 0; c < 8; ++c) {
      clients.emplace_back([&, c] {
        httplib::Client http("127.0.0.1", server.port());
        for (int i = 0; i < 6; ++i) {
          const std::string& id = models[(c + i) % models.size()];
          auto result = http.Post(("/api/models/" + id + "/activate").c_str(), server.auth(), "{}",
                                  "application/json");
          EXPECT_TRUE(result && result->status == 200);
        }
      });
    }
    for (auto& client : clients) client.join();
    active = server.get("/api/models")["active"];
    EXPECT_EQ(Store(data_dir_).setting("active_model").value_or(""), active);
    // New decompositions use the model the list calls active.
    EXPECT_EQ(server.upload(kYongPng)["model"], active);
  }
  RunningServer restarted(data_dir_);
  EXPECT_EQ(restarted.get("/api/models")["active"], active);
}

TEST_F(ServerTest, NoAuthRefusesChangesFromForeignPages) {
  RunningServer server(data_dir_, 0, [](ServerOptions& options) { options.no_auth = true; });
  const std::string own = "127.0.0.1:" + std::to_string(server.port());
  const auto post = [&](const httplib::Headers& headers) {
    auto result = server.client().Post("/api/stop", headers, "{}", "application/json");
    EXPECT_TRUE(result);
    return result ? result->status : 0;
  };
  EXPECT_EQ(post({}), 200);                             // curl and scripts send no Origin
  EXPECT_EQ(post({{"Origin", "http://" + own}}), 200);  // the server's own UI
  // Another site, a file:// page or sandboxed frame ("null"), another local port.
  for (const std::string& origin :
       {std::string("http://evil.example"), std::string("null"),
        "http://127.0.0.1:" + std::to_string(server.port() + 1), "https://" + own}) {
    SCOPED_TRACE(origin);
    auto result = server.client().Post("/api/stop", {{"Origin", origin}}, "{}", "application/json");
    ASSERT_TRUE(result);
    EXPECT_EQ(result->status, 403);
    EXPECT_NE(json::parse(result->body)["error"].get<std::string>().find("cross-origin"),
              std::string::npos);
  }
  // DNS rebinding: a foreign name resolving to loopback sends a Host matching its Origin;
  // the Host check refuses it first, on every route (hardening_test.cpp).
  EXPECT_EQ(post({{"Host", "evil.example:" + std::to_string(server.port())},
                  {"Origin", "http://evil.example:" + std::to_string(server.port())}}),
            421);
  // What was refused changed nothing: the controller is still the built-in one.
  auto put = server.client().Put("/api/controller", {{"Origin", "http://evil.example"}},
                                 R"({"url": "tcp://10.0.0.1:23"})", "application/json");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 403);
  EXPECT_EQ(server.get("/api/controller")["builtin"], true);
  // Reads are not changes: a GET from anywhere is answered (the UI's images, event streams).
  auto read = server.client().Get("/api/health", {{"Origin", "http://evil.example"}});
  ASSERT_TRUE(read);
  EXPECT_EQ(read->status, 200);
}

TEST(OwnOrigin, IsTheServersOwnLoopbackAddressOnly) {
  EXPECT_TRUE(isOwnOrigin("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(isOwnOrigin("http://localhost:8080", "localhost:8080"));
  EXPECT_TRUE(isOwnOrigin("http://[::1]:8080", "[::1]:8080"));
  EXPECT_FALSE(isOwnOrigin("http://localhost:3000", "localhost:8080"));
  EXPECT_FALSE(isOwnOrigin("http://evil.example:8080", "evil.example:8080"));
  EXPECT_FALSE(isOwnOrigin("http://127.0.0.1:8080", ""));
  EXPECT_FALSE(isOwnOrigin("null", "127.0.0.1:8080"));
}

/// Every POST, PUT and DELETE that docs/api.md lists, with sample ids for its placeholders.
std::vector<std::pair<std::string, std::string>> documentedMutatingRoutes() {
  const std::string api = readFile(std::string(SHUFA_SOURCE_DIR) + "/docs/api.md");
  const std::regex route("`(POST|PUT|DELETE) (/api/[^` ?]*)");
  const std::regex placeholder("\\{[a-z_]+\\}");
  std::set<std::pair<std::string, std::string>> routes;
  for (std::sregex_iterator it(api.begin(), api.end(), route), end; it != end; ++it) {
    std::string path = std::regex_replace((*it)[2].str(), placeholder, "0123456789abcdef");
    routes.insert({(*it)[1].str(), path});
  }
  // "POST /api/jobs/{id}/pause, /resume, /cancel": the short forms name routes too.
  const std::regex short_form("`(/resume|/cancel)`");
  for (std::sregex_iterator it(api.begin(), api.end(), short_form), end; it != end; ++it)
    routes.insert({"POST", "/api/jobs/0123456789abcdef" + (*it)[1].str()});
  return {routes.begin(), routes.end()};
}

TEST_F(ServerTest, EveryMutatingRouteNeedsTheToken) {
  RunningServer server(data_dir_);
  auto routes = documentedMutatingRoutes();
  ASSERT_GE(routes.size(), 20u) << "docs/api.md lists the routes as `METHOD /api/...`";
  // The check comes before routing: a route added later and not yet documented is covered.
  routes.push_back({"POST", "/api/not-yet-a-route"});
  routes.push_back({"DELETE", "/api/characters/0123456789abcdef"});
  const std::string token = server.auth().find("Authorization")->second.substr(7);
  const std::vector<httplib::Headers> wrong = {
      {},
      {{"Authorization", "Bearer "}},
      {{"Authorization", "Bearer " + token.substr(0, token.size() - 1)}},
      {{"Authorization", "Bearer " + token + "0"}},
      {{"Authorization", "Basic " + token}},
      {{"Authorization", token}}};
  for (const auto& [method, path] : routes) {
    for (const auto& headers : wrong) {
      SCOPED_TRACE(method + " " + path);
      httplib::Result result =
          method == "POST"  ? server.client().Post(path.c_str(), headers, "{}", "application/json")
          : method == "PUT" ? server.client().Put(path.c_str(), headers, "{}", "application/json")
                            : server.client().Delete(path.c_str(), headers);
      ASSERT_TRUE(result);
      EXPECT_EQ(result->status, 401);
      EXPECT_TRUE(json::parse(result->body).contains("error"));
    }
  }
  // With the token the same requests reach their routes (none answers 401); a body that is
  // not an object keeps them from doing work (a training, an upload).
  for (const auto& [method, path] : routes) {
    const httplib::Headers& headers = server.auth();
    httplib::Result result =
        method == "POST"  ? server.client().Post(path.c_str(), headers, "[]", "application/json")
        : method == "PUT" ? server.client().Put(path.c_str(), headers, "[]", "application/json")
                          : server.client().Delete(path.c_str(), headers);
    ASSERT_TRUE(result) << method << " " << path;
    EXPECT_NE(result->status, 401) << method << " " << path;
  }
}

TEST_F(ServerTest, RequestInputsAreBounded) {
  RunningServer server(data_dir_);
  const auto status = [](const httplib::Result& result) { return result ? result->status : 0; };
  // A JSON request body past 1 MiB (uploads have their own 20 MiB limit).
  const std::string big = json{{"character", std::string(kMaxJsonBodyBytes, 'a')}}.dump();
  auto result = server.client().Post("/api/jobs", server.auth(), big, "application/json");
  EXPECT_EQ(status(result), 413);
  EXPECT_NE(json::parse(result->body)["error"].get<std::string>().find("at most"),
            std::string::npos);
  // (Uploads past 20 MiB: BadUploadsAreRefusedClearly, 413 or a closed connection.)
  // Strings: a controller URL, a teacher's name, a model's name.
  server.put("/api/controller", {{"url", "tcp://" + std::string(600, 'h') + ":23"}}, 400);
  const std::string character = server.upload(kYongPng)["id"];
  server.put("/api/characters/" + character + "/strokes/0/label",
             {{"type", "横"}, {"teacher", std::string(201, 't')}}, 400);
  server.post("/api/models", {{"name", std::string(201, 'm')}}, 400);
  // Counts: arm files of one's own.
  json arm = json::parse(readFile(control::defaultArmPath()));
  for (int i = 0; i < 64; ++i) {
    arm["name"] = "arm" + std::to_string(i);
    server.post("/api/arms", arm, 201);
  }
  arm["name"] = "one-too-many";
  EXPECT_NE(server.post("/api/arms", arm, 409)["error"].get<std::string>().find("at most 64"),
            std::string::npos);
  arm["name"] = "arm0";  // replacing one stays allowed
  server.post("/api/arms", arm, 201);
  server.del("/api/arms/arm1", 200);
  arm["name"] = "one-too-many";
  server.post("/api/arms", arm, 201);
}

TEST(ConstantTimeEqual, ComparesWholeStringsOfAnyLength) {
  EXPECT_TRUE(constantTimeEqual("abc", "abc"));
  EXPECT_TRUE(constantTimeEqual("", ""));
  EXPECT_FALSE(constantTimeEqual("abc", "abd"));
  EXPECT_FALSE(constantTimeEqual("abc", "ab"));
  EXPECT_FALSE(constantTimeEqual("ab", "abc"));
  EXPECT_FALSE(constantTimeEqual("abc", std::string("abc\0", 4)));
  EXPECT_FALSE(constantTimeEqual("", "a"));
}

}  // namespace
}  // namespace shufa::server
