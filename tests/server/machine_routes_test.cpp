// The Machine routes over real HTTP against a simulated controller that powers up as a real
// GRBL board does (position 0, the firmware's slow default rates), over real TCP: the
// refusals name what to do, set-pose and configure fix them, STOP mid-stroke, park, resume
// from a stroke, and jogs or console lines that would move the arm unchecked are refused.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "armsim/simulator.hpp"
#include "control/kinematics.hpp"
#include "control/plan.hpp"
#include "control/recovery.hpp"
#include "server/running_server.hpp"
#include "server/test_files.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;
using test_support::RunningServer;
using test_support::ServerTest;

constexpr double kDeg = std::numbers::pi / 180;

double heightOf(const armsim::Joints& joints_deg) {
  static const control::Arm arm = control::readArm(control::defaultArmPath());
  const std::vector<double> q = {joints_deg[0] * kDeg, joints_deg[1] * kDeg, joints_deg[2] * kDeg,
                                 joints_deg[3] * kDeg};
  return control::tipOnBoard(arm, control::Board{}, q).height_mm;
}

struct PoweredOnController {
  explicit PoweredOnController(double time_scale) : PoweredOnController(optionsAt(time_scale)) {}
  explicit PoweredOnController(const armsim::SimulatorOptions& options)
      : simulator(std::make_unique<armsim::Simulator>(options)) {
    simulator->start();
  }
  static armsim::SimulatorOptions optionsAt(double time_scale) {
    armsim::SimulatorOptions options;
    options.time_scale = time_scale;
    return options;
  }
  std::string url() const { return "tcp://127.0.0.1:" + std::to_string(simulator->port()); }
  bool waitForPenDown(size_t from_move) const {
    for (int i = 0; i < 500; ++i) {
      const auto log = simulator->log();
      for (size_t m = from_move; m < log.size(); ++m)
        if (heightOf(log[m].joints_deg) < 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  std::unique_ptr<armsim::Simulator> simulator;
};

class MachineRoutesTest : public ServerTest {
 protected:
  std::unique_ptr<RunningServer> serve(const PoweredOnController& controller) {
    const std::string url = controller.url();
    return std::make_unique<RunningServer>(
        data_dir_, 0, [url](ServerOptions& options) { options.controller_url = url; });
  }
  std::string plannedJob(RunningServer& server) {
    const std::string character = server.upload(test_support::kYongPng)["id"];
    return server.post("/api/jobs", {{"character", character}}, 201)["id"];
  }
  /// Declared at home, rates from the arm file, the job dispatched.
  void setUpAndDispatch(RunningServer& server, const std::string& job) {
    server.post("/api/controller/set-pose", {{"home", true}}, 200);
    server.post("/api/controller/configure", json::object(), 200);
    server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  }
  /// Until the controller has acknowledged some of the job.
  void waitForProgress(RunningServer& server, const std::string& job) {
    for (int i = 0; i < 400 && server.get("/api/jobs/" + job).value("progress", 0.0) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  json waitUntilIdle(RunningServer& server) {
    json status;
    for (int i = 0; i < 400; ++i) {
      status = server.get("/api/controller/status");
      if (!status.value("busy", true)) return status;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return status;
  }
};

TEST_F(MachineRoutesTest, PowerOnSetPoseConfigureWriteStopResume) {
  PoweredOnController controller(0.1);
  auto server = serve(controller);
  const std::string job = plannedJob(*server);

  json status = server->get("/api/controller/status");
  EXPECT_EQ(status["state"], "Idle");
  EXPECT_EQ(status["joints_deg"], json({0.0, 0.0, 0.0, 0.0}));
  EXPECT_TRUE(status["pen_down"].get<bool>());  // 0,0,0,0 reaches through the board
  EXPECT_TRUE(status["declared"].is_null());

  json refused = server->post("/api/jobs/" + job + "/dispatch", json::object(), 409);
  EXPECT_EQ(refused["remedy"], "set-pose") << refused;
  EXPECT_TRUE(controller.simulator->log().empty());

  status = server->post("/api/controller/set-pose", {{"home", true}}, 200);
  EXPECT_NEAR(status["joints_deg"][1].get<double>(), -60, 1e-9);
  EXPECT_EQ(status["declared"]["how"], "set-pose");
  EXPECT_FALSE(status["pen_down"].get<bool>());

  // The firmware's own 500 deg/min would stretch the job: refused, naming the fix.
  refused = server->post("/api/jobs/" + job + "/dispatch", json::object(), 409);
  EXPECT_EQ(refused["remedy"], "configure") << refused;
  EXPECT_GT(refused["controller_s"].get<double>(), 1.1 * refused["planned_s"].get<double>());

  const json configured = server->post("/api/controller/configure", json::object(), 200);
  ASSERT_EQ(configured["changes"].size(), 8u);
  const control::Arm arm = control::readArm(control::defaultArmPath());
  EXPECT_EQ(configured["changes"][0]["key"], 110);
  EXPECT_NEAR(configured["changes"][0]["old"].get<double>(), 500, 1e-9);
  EXPECT_NEAR(configured["changes"][0]["new"].get<double>(),
              arm.joints[0].max_velocity_rad_s / kDeg * 60, 1e-3);

  // Written, then STOP with the pen on the paper.
  server->post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  ASSERT_TRUE(controller.waitForPenDown(0));
  server->post("/api/stop", json::object(), 200);
  const json stopped = server->waitForJob(job, "cancelled");
  ASSERT_EQ(stopped["state"], "cancelled") << stopped;
  EXPECT_GE(stopped["last_acked_stroke"].get<int>(), 1);
  status = waitUntilIdle(*server);
  // Machine commands refuse nothing now; a plain dispatch would drag the pen: "park".
  refused = server->post("/api/jobs/" + job + "/dispatch", json::object(), 409);
  EXPECT_EQ(refused["remedy"], "park") << refused;

  // Resumed at stroke 2: lift first, then the rest, done.
  const size_t stopped_at = controller.simulator->log().size();
  const double stopped_height = heightOf(controller.simulator->position_deg());
  server->post("/api/jobs/" + job + "/dispatch", {{"from_stroke", 2}}, 202);
  const json done = server->waitForJob(job, "done");
  ASSERT_EQ(done["state"], "done") << done;
  EXPECT_EQ(done["remaining_s"], 0);
  EXPECT_GT(done["elapsed_s"].get<double>(), 0);
  EXPECT_EQ(done["last_acked_stroke"], done["strokes"]);
  const auto log = controller.simulator->log();
  ASSERT_GT(log.size(), stopped_at + 5);
  EXPECT_GT(heightOf(log[stopped_at + 1].joints_deg), stopped_height);
  EXPECT_GT(heightOf(log[stopped_at + 2].joints_deg), heightOf(log[stopped_at + 1].joints_deg));
  const json listed = server->get("/api/jobs")["jobs"][0];
  EXPECT_EQ(listed["id"], job);
  EXPECT_EQ(listed["state"], "done");
  EXPECT_GT(listed["elapsed_s"].get<double>(), 0);
}

TEST_F(MachineRoutesTest, ParkAfterAStopLiftsThenGoesHome) {
  PoweredOnController controller(0.1);
  auto server = serve(controller);
  const std::string job = plannedJob(*server);
  setUpAndDispatch(*server, job);
  ASSERT_TRUE(controller.waitForPenDown(0));
  server->post("/api/jobs/" + job + "/cancel", json::object(), 200);
  server->waitForJob(job, "cancelled");
  waitUntilIdle(*server);
  const size_t stopped_at = controller.simulator->log().size();
  const json park = server->post("/api/controller/park", json::object(), 202);
  EXPECT_EQ(park["id"].get<std::string>().rfind("park-", 0), 0u);
  const json after = waitUntilIdle(*server);
  EXPECT_FALSE(after["pen_down"].get<bool>());
  const control::Arm arm = control::readArm(control::defaultArmPath());
  for (size_t j = 0; j < 4; ++j)
    EXPECT_NEAR(after["joints_deg"][j].get<double>(), arm.home_rad[j] / kDeg, 1e-3);
  const auto log = controller.simulator->log();
  ASSERT_GT(log.size(), stopped_at + 2);
  EXPECT_GE(heightOf(log[stopped_at + 1].joints_deg), heightOf(log[stopped_at].joints_deg) - 0.01);
  // And the job goes again, whole, from home.
  server->post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  EXPECT_EQ(server->waitForJob(job, "done")["state"], "done");
}

TEST_F(MachineRoutesTest, RefusalsSendNothing) {
  PoweredOnController controller(0);
  auto server = serve(controller);
  server->post("/api/controller/set-pose", {{"home", true}}, 200);
  const std::string received = controller.simulator->received();

  json refused = server->post("/api/controller/jog", {{"joint", 4}, {"by_deg", 80}}, 409);
  EXPECT_NE(refused["error"].get<std::string>().find("joint 4"), std::string::npos) << refused;
  refused = server->post("/api/controller/jog", {{"board_mm", {0, 0, -130}}}, 409);
  EXPECT_NE(refused["error"].get<std::string>().find("into the board"), std::string::npos)
      << refused;
  refused = server->post("/api/controller/set-pose", {{"joints_deg", {0, -60, 95, -30}}}, 409);
  EXPECT_NE(refused["error"].get<std::string>().find("joint 3"), std::string::npos) << refused;
  refused = server->post("/api/controller/home", json::object(), 409);
  EXPECT_NE(refused["error"].get<std::string>().find("homing switches"), std::string::npos);
  server->post("/api/controller/console", {{"line", "G1 X10 F100"}}, 400);
  server->post("/api/controller/console", {{"line", "$J=G91 X5 F100"}}, 400);
  server->post("/api/controller/console", {{"line", "$N0=G1 X10 F100"}}, 400);  // at each reset
  server->post("/api/controller/console", {{"line", "$RST=*"}}, 400);
  server->post("/api/controller/console", {{"line", "$H"}}, 400);
  server->post("/api/controller/jog", {{"joint", 9}, {"by_deg", 1}}, 400);
  server->post("/api/controller/jog", json::object(), 400);
  // Whatever went out, no motion did: not one G1 or $J= past the set-pose.
  const std::string sent = controller.simulator->received().substr(received.size());
  EXPECT_EQ(sent.find("G1"), std::string::npos) << sent;
  EXPECT_EQ(sent.find("$J="), std::string::npos) << sent;
  EXPECT_TRUE(controller.simulator->log().empty());

  const json console = server->post("/api/controller/console", {{"line", "$$"}}, 200);
  EXPECT_TRUE(console["ok"].get<bool>());
  EXPECT_NE(console["lines"].dump().find("$110="), std::string::npos);
  EXPECT_TRUE(server->post("/api/controller/console", {{"line", "$110=600"}}, 200)["ok"]);

  const json jogged =
      server->post("/api/controller/jog", {{"joint", 1}, {"by_deg", 5}, {"wait", true}}, 200);
  EXPECT_NEAR(jogged["joints_deg"][0].get<double>(), 5, 1e-3);
  EXPECT_EQ(controller.simulator->log().size(), 1u);
}

TEST_F(MachineRoutesTest, HomingRequiredThenHomeThenWrite) {
  armsim::SimulatorOptions options = PoweredOnController::optionsAt(0.05);
  options.homing = true;
  options.settings = "arm";
  PoweredOnController controller(options);
  auto server = serve(controller);
  EXPECT_EQ(server->get("/api/controller/status")["state"], "Alarm");
  // The shipped arm has no switches: refused, and says so.
  const json refused = server->post("/api/controller/home", json::object(), 409);
  EXPECT_NE(refused["error"].get<std::string>().find("homing switches"), std::string::npos);
  json arm = json::parse(test_support::readFile(control::defaultArmPath()));
  arm["name"] = "homing-arm";
  arm["homing_switches"] = true;
  server->post("/api/arms", arm, 201);
  const json homed = server->post("/api/controller/home", {{"arm", "homing-arm"}}, 200);
  EXPECT_EQ(homed["state"], "Idle");
  EXPECT_NEAR(homed["joints_deg"][2].get<double>(), 90, 1e-3);
  EXPECT_EQ(homed["declared"]["how"], "home");
  const std::string character = server->upload(test_support::kYongPng)["id"];
  const std::string job =
      server->post("/api/jobs", {{"character", character}, {"arm", "homing-arm"}}, 201)["id"];
  server->post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  EXPECT_EQ(server->waitForJob(job, "done")["state"], "done");
}

TEST_F(MachineRoutesTest, AResumeRightAfterAPauseIsAnswered) {
  PoweredOnController controller(1);  // the job takes its real 7 s
  auto server = serve(controller);
  const std::string job = plannedJob(*server);
  setUpAndDispatch(*server, job);
  waitForProgress(*server, job);
  for (int round = 0; round < 4; ++round) {
    EXPECT_EQ(server->post("/api/jobs/" + job + "/pause", json::object(), 200)["state"], "paused");
    EXPECT_EQ(server->post("/api/jobs/" + job + "/resume", json::object(), 200)["state"],
              "running");
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    EXPECT_EQ(server->get("/api/jobs/" + job)["state"], "running") << "round " << round;
  }
  // And the arm really runs again (GRBL ignores a resume until the hold has come to rest).
  const auto before = controller.simulator->position_deg();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_NE(controller.simulator->position_deg(), before);
  server->post("/api/jobs/" + job + "/cancel", json::object(), 200);
  EXPECT_EQ(server->waitForJob(job, "cancelled")["state"], "cancelled");
}

TEST_F(MachineRoutesTest, MachineCommandsWaitForARunningJobButStopDoesNot) {
  PoweredOnController controller(0.5);
  auto server = serve(controller);
  const std::string job = plannedJob(*server);
  setUpAndDispatch(*server, job);
  waitForProgress(*server, job);
  const json busy = server->post("/api/controller/jog", {{"joint", 1}, {"by_deg", 1}}, 409);
  EXPECT_NE(busy["error"].get<std::string>().find("busy"), std::string::npos) << busy;
  server->post("/api/controller/park", json::object(), 409);
  const json status = server->get("/api/controller/status");
  EXPECT_TRUE(status["busy"].get<bool>());
  EXPECT_EQ(status["job"]["id"], job);
  EXPECT_GT(status["remaining_s"].get<double>(), 0);
  EXPECT_EQ(server->post("/api/stop", json::object(), 200)["stopped"], 1);
  EXPECT_EQ(server->waitForJob(job, "cancelled")["state"], "cancelled");
}

}  // namespace
}  // namespace shufa::server
