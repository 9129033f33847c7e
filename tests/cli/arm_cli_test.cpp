// A working day with an arm that powers up as a real GRBL controller does (position 0, the
// firmware's own slow rates), driven through the real shufa binary over TCP: status,
// set-pose, configure, write, Ctrl-C mid-stroke, park, resume from a stroke, jogs refused.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <thread>

#include "armsim/simulator.hpp"
#include "cli/cli_run.hpp"
#include "control/kinematics.hpp"
#include "control/plan.hpp"
#include "control/recovery.hpp"

namespace shufa {
namespace {

namespace fs = std::filesystem;
using test::shufa;

const std::string kYong = std::string(SHUFA_SOURCE_DIR) + "/assets/samples/yong.png";
constexpr double kDeg = std::numbers::pi / 180;

control::Arm shippedArm() { return control::readArm(control::defaultArmPath()); }

/// A controller as it powers up: position 0, firmware default rates, no soft limits.
std::unique_ptr<armsim::Simulator> poweredOn(double time_scale, bool homing = false) {
  armsim::SimulatorOptions options;
  options.time_scale = time_scale;
  options.homing = homing;
  auto simulator = std::make_unique<armsim::Simulator>(options);
  simulator->start();
  return simulator;
}

std::string urlOf(const armsim::Simulator& simulator) {
  return "tcp://127.0.0.1:" + std::to_string(simulator.port());
}

double heightOf(const armsim::Joints& joints_deg) {
  const std::vector<double> q = {joints_deg[0] * kDeg, joints_deg[1] * kDeg, joints_deg[2] * kDeg,
                                 joints_deg[3] * kDeg};
  return control::tipOnBoard(shippedArm(), control::Board{}, q).height_mm;
}

bool nearPose(const armsim::Joints& joints_deg, const std::vector<double>& pose_rad) {
  for (int j = 0; j < 4; ++j)
    if (std::abs(joints_deg[j] - pose_rad[j] / kDeg) > 1e-3) return false;
  return true;
}

/// `shufa write` in the background, its stderr in a file.
struct BackgroundWrite {
  pid_t pid = -1;
  fs::path err = fs::temp_directory_path() / ("shufa-arm-cli-" + std::to_string(::getpid()));

  explicit BackgroundWrite(const std::vector<std::string>& arguments) {
    pid = ::fork();
    if (pid == 0) {
      std::freopen(err.c_str(), "w", stderr);
      std::freopen("/dev/null", "w", stdout);
      std::vector<char*> argv = {const_cast<char*>(SHUFA_BINARY)};
      for (const auto& argument : arguments) argv.push_back(const_cast<char*>(argument.c_str()));
      argv.push_back(nullptr);
      ::execv(SHUFA_BINARY, argv.data());
      ::_exit(127);
    }
  }
  int wait() {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string error() const {
    std::ifstream in(err);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  ~BackgroundWrite() { fs::remove(err); }
};

/// Waits until the simulated pen is on the paper (a logged move ends on or in the board).
bool waitForPenDown(const armsim::Simulator& simulator, size_t from_move) {
  for (int i = 0; i < 400; ++i) {
    const auto log = simulator.log();
    for (size_t m = from_move; m < log.size(); ++m)
      if (heightOf(log[m].joints_deg) < 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

/// "7.2 s planned" from shufa write's stderr.
double plannedSeconds(const std::string& text) {
  const size_t at = text.find(" s planned");
  if (at == std::string::npos) return -1;
  const size_t start = text.rfind(' ', at - 1);
  return std::stod(text.substr(start + 1, at - start - 1));
}

TEST(ArmCli, PowerOnToFinishedPageAndBackAfterAStop) {
  auto simulator = poweredOn(0.2);
  const std::string url = urlOf(*simulator);
  const control::Arm arm = shippedArm();

  // Power-up: the controller counts 0 on every axis, which puts the tip inside the board.
  const auto status = shufa("arm status " + url);
  ASSERT_EQ(status.exit_code, 0) << status.error;
  EXPECT_NE(status.output.find("J1 0.000, J2 0.000, J3 0.000, J4 0.000"), std::string::npos)
      << status.output;
  const auto refused = shufa("write " + kYong + " --dispatch " + url);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.error.find("shufa arm set-pose"), std::string::npos) << refused.error;
  EXPECT_TRUE(simulator->log().empty());

  // Declared at home: the work position reads the arm file's home pose; nothing moved.
  const auto declared = shufa("arm set-pose " + url + " --home");
  ASSERT_EQ(declared.exit_code, 0) << declared.error;
  EXPECT_NE(declared.output.find("J2 -60.000, J3 90.000, J4 -30.000"), std::string::npos)
      << declared.output;
  EXPECT_TRUE(simulator->log().empty());

  // The controller's rates and accelerations from the arm file, old and new shown.
  const auto configured = shufa("arm configure " + url);
  ASSERT_EQ(configured.exit_code, 0) << configured.error;
  char expected[128];
  std::snprintf(expected, sizeof expected, "$110 (max rate, deg/min): 500.000 -> %.3f",
                arm.joints[0].max_velocity_rad_s / kDeg * 60);
  EXPECT_NE(configured.output.find(expected), std::string::npos) << configured.output;
  std::snprintf(expected, sizeof expected, "$123 (acceleration, deg/s^2): 10.000 -> %.3f",
                arm.joints[3].max_acceleration_rad_s2 / kDeg);
  EXPECT_NE(configured.output.find(expected), std::string::npos) << configured.output;

  // Ctrl-C with the pen on the paper: cancelled, and the way out is named.
  {
    BackgroundWrite write({"write", kYong, "--dispatch", url});
    ASSERT_TRUE(waitForPenDown(*simulator, 0));
    ::kill(write.pid, SIGINT);
    EXPECT_EQ(write.wait(), 1);
    EXPECT_NE(write.error().find("cancelled"), std::string::npos) << write.error();
    EXPECT_NE(write.error().find("shufa arm park " + url), std::string::npos) << write.error();
  }
  const size_t stopped_at = simulator->log().size();
  const double stopped_height = heightOf(simulator->position_deg());

  // Park: straight up first, then home.
  const auto parked = shufa("arm park " + url);
  ASSERT_EQ(parked.exit_code, 0) << parked.error;
  const auto after_park = simulator->log();
  ASSERT_GT(after_park.size(), stopped_at);
  double previous = stopped_height;
  size_t m = stopped_at;
  for (; m < after_park.size() && heightOf(after_park[m].joints_deg) < arm.pen.lift_mm; ++m) {
    // The first move goes to the reported pose (0.001 degree steps): microns either way.
    EXPECT_GT(heightOf(after_park[m].joints_deg), previous - 0.01) << "move " << m;
    previous = heightOf(after_park[m].joints_deg);
  }
  EXPECT_LT(m, after_park.size());
  EXPECT_TRUE(nearPose(simulator->position_deg(), arm.home_rad));

  // Written again, whole, in the planned time (the controller's log, first move aside).
  const size_t before = simulator->log().size();
  const auto again = shufa("write " + kYong + " --dispatch " + url);
  ASSERT_EQ(again.exit_code, 0) << again.error;
  EXPECT_EQ(again.error.find("slow"), std::string::npos) << again.error;
  const auto log = simulator->log();
  double run_s = 0;
  for (size_t k = before + 1; k < log.size(); ++k) run_s += log[k].duration_s;
  const double planned_s = plannedSeconds(again.error);
  ASSERT_GT(planned_s, 1) << again.error;
  EXPECT_NEAR(run_s, planned_s, 0.1 * planned_s);
}

TEST(ArmCli, SlowControllerDefaultsWarnNamingConfigure) {
  auto simulator = poweredOn(0);
  const std::string url = urlOf(*simulator);
  ASSERT_EQ(shufa("arm set-pose " + url + " --home").exit_code, 0);
  const auto slow = shufa("write " + kYong + " --dispatch " + url);
  EXPECT_EQ(slow.exit_code, 0) << slow.error;
  EXPECT_NE(slow.error.find("will slow this job"), std::string::npos) << slow.error;
  EXPECT_NE(slow.error.find("shufa arm configure " + url), std::string::npos) << slow.error;
  // The simulator ran it at its 500 deg/min: far longer than planned, as the warning said.
  double run_s = 0;
  const auto log = simulator->log();
  for (size_t k = 1; k < log.size(); ++k) run_s += log[k].duration_s;
  EXPECT_GT(run_s, 1.1 * plannedSeconds(slow.error));
}

TEST(ArmCli, HomingRequiredThenHomeThenWrite) {
  auto simulator = poweredOn(0, /*homing=*/true);
  const std::string url = urlOf(*simulator);
  const auto locked = shufa("arm status " + url);
  ASSERT_EQ(locked.exit_code, 0) << locked.error;
  EXPECT_NE(locked.output.find("state: Alarm"), std::string::npos) << locked.output;

  // The shipped arm file has no switches: home is refused, and says why.
  const auto no_switches = shufa("arm home " + url);
  EXPECT_EQ(no_switches.exit_code, 1);
  EXPECT_NE(no_switches.error.find("no homing switches"), std::string::npos) << no_switches.error;

  const fs::path arm_file = fs::temp_directory_path() / "shufa-arm-homing.json";
  {
    std::ifstream in(control::defaultArmPath());
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text.insert(text.find('{') + 1, "\n  \"homing_switches\": true,");
    std::ofstream(arm_file) << text;
  }
  const auto homed = shufa("arm home " + url + " --arm " + arm_file.string());
  ASSERT_EQ(homed.exit_code, 0) << homed.error;
  EXPECT_NE(homed.output.find("state: Idle"), std::string::npos) << homed.output;
  EXPECT_NE(homed.output.find("J2 -60.000, J3 90.000, J4 -30.000"), std::string::npos)
      << homed.output;
  ASSERT_EQ(shufa("arm configure " + url).exit_code, 0);
  const auto written =
      shufa("write " + kYong + " --dispatch " + url + " --arm " + arm_file.string());
  EXPECT_EQ(written.exit_code, 0) << written.error;
  EXPECT_NE(written.output.find("done"), std::string::npos) << written.output;
  fs::remove(arm_file);
}

TEST(ArmCli, StopMidStrokeThenResumeFromAStrokeLiftsFirst) {
  auto simulator = poweredOn(0.2);
  const std::string url = urlOf(*simulator);
  ASSERT_EQ(shufa("arm set-pose " + url + " --home").exit_code, 0);
  ASSERT_EQ(shufa("arm configure " + url).exit_code, 0);
  {
    BackgroundWrite write({"write", kYong, "--dispatch", url});
    ASSERT_TRUE(waitForPenDown(*simulator, 0));
    ::kill(write.pid, SIGINT);
    EXPECT_EQ(write.wait(), 1);
  }
  const size_t stopped_at = simulator->log().size();
  const double stopped_height = heightOf(simulator->position_deg());
  ASSERT_LT(stopped_height, 1.0);  // stopped on (or just above) the paper

  // A plain write refuses to drag the pen; resuming lifts first.
  const auto resumed = shufa("write " + kYong + " --dispatch " + url + " --from-stroke 3");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.error;
  EXPECT_NE(resumed.error.find("resuming at stroke 3"), std::string::npos) << resumed.error;
  const auto log = simulator->log();
  ASSERT_GT(log.size(), stopped_at + 2);
  // The joint log: first up along the normal to the travel height, pen never down until the
  // re-entry has travelled.
  const control::Arm arm = shippedArm();
  const control::PlanParams params;
  double previous = stopped_height;
  size_t m = stopped_at;
  for (; m < log.size() && heightOf(log[m].joints_deg) < arm.pen.lift_mm; ++m) {
    EXPECT_GT(heightOf(log[m].joints_deg), previous - 0.01) << "move " << m;
    previous = heightOf(log[m].joints_deg);
  }
  ASSERT_LT(m, log.size());
  // Lifted to the travel height before the pen comes down again.
  size_t first_down = m;
  while (first_down < log.size() && heightOf(log[first_down].joints_deg) > 0) ++first_down;
  ASSERT_LT(first_down, log.size());
  double highest = 0;
  for (size_t k = stopped_at; k < first_down; ++k)
    highest = std::max(highest, heightOf(log[k].joints_deg));
  EXPECT_NEAR(highest, arm.pen.lift_mm + params.approach_mm, 0.1);
  EXPECT_GT(heightOf(simulator->position_deg()), arm.pen.lift_mm);  // the job's own end
}

TEST(ArmCli, JogsPastALimitOrThroughTheBoardAreRefusedWithNothingSent) {
  auto simulator = poweredOn(0);
  const std::string url = urlOf(*simulator);
  ASSERT_EQ(shufa("arm set-pose " + url + " --home").exit_code, 0);
  const auto past = shufa("arm jog " + url + " --joint 4 --by 20");  // -30 + 20 fine
  ASSERT_EQ(past.exit_code, 0) << past.error;
  const size_t moved = simulator->log().size();
  EXPECT_EQ(moved, 1u);
  const auto beyond = shufa("arm jog " + url + " --joint 4 --by 60");  // -10 + 60 > 45
  EXPECT_EQ(beyond.exit_code, 1);
  EXPECT_NE(beyond.error.find("joint 4"), std::string::npos) << beyond.error;
  EXPECT_NE(beyond.error.find("45.0"), std::string::npos) << beyond.error;
  const auto through = shufa("arm jog " + url + " --board 0,0,-150");
  EXPECT_EQ(through.exit_code, 1);
  EXPECT_NE(through.error.find("into the board"), std::string::npos) << through.error;
  EXPECT_EQ(simulator->log().size(), moved);
  const auto bad_pose = shufa("arm set-pose " + url + " --joints 0,-60,90,-50");
  EXPECT_EQ(bad_pose.exit_code, 1);
  EXPECT_NE(bad_pose.error.find("joint 4"), std::string::npos) << bad_pose.error;
  const auto usage = shufa("arm jog " + url + " --joint 4");
  EXPECT_EQ(usage.exit_code, 2);
  const auto board_jog = shufa("arm jog " + url + " --board 10,0,5");
  EXPECT_EQ(board_jog.exit_code, 0) << board_jog.error;
  EXPECT_NE(board_jog.output.find("pen up"), std::string::npos) << board_jog.output;
}

}  // namespace
}  // namespace shufa
