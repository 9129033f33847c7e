// shufa write end to end: the real binary plans the bundled 永 and streams it over TCP to the
// arm simulator, or writes G-code that replays in the simulator to the same joint log.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "armsim/grbl_client.hpp"
#include "armsim/simulator.hpp"
#include "cli/cli_run.hpp"
#include "control/kinematics.hpp"
#include "dispatch/dispatch.hpp"

namespace shufa {
namespace {

namespace fs = std::filesystem;
using test::shufa;

const std::string kYong = std::string(SHUFA_SOURCE_DIR) + "/assets/samples/yong.png";

armsim::SimulatorOptions fastSimulator() {
  armsim::SimulatorOptions options;
  options.time_scale = 0;
  options.rx_buffer_bytes = 128;
  options.power_on = "home";  // an arm already set up; tests/cli/arm_cli_test.cpp starts at 0
  options.settings = "arm";
  return options;
}

std::vector<std::string> readLines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

int lineCount(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

TEST(WriteCli, GcodeFileReplaysInArmsimToTheSameJointLog) {
  const fs::path gcode = fs::temp_directory_path() / "shufa-write-test.gcode";
  const auto written = shufa("write " + kYong + " --gcode " + gcode.string());
  ASSERT_EQ(written.exit_code, 0) << written.error;
  const std::vector<std::string> lines = readLines(gcode);
  ASSERT_GT(lines.size(), 100u);

  armsim::Simulator streamed(fastSimulator());
  streamed.start();
  const auto run =
      shufa("write " + kYong + " --dispatch tcp://127.0.0.1:" + std::to_string(streamed.port()));
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_NE(run.output.find("done"), std::string::npos) << run.output;

  armsim::Simulator replayed(fastSimulator());
  replayed.start();
  dispatch::Streamer streamer(
      dispatch::openTransport("tcp://127.0.0.1:" + std::to_string(replayed.port())));
  streamer.connect();
  const dispatch::StreamResult result = streamer.stream(lines);
  ASSERT_EQ(result.outcome, dispatch::Outcome::Done) << result.error;
  EXPECT_LE(result.max_unacked_bytes, 127);

  const auto a = streamed.log(), b = replayed.log();
  size_t motions = 0;
  for (const auto& line : lines) motions += line.rfind("G1 ", 0) == 0;
  ASSERT_EQ(a.size(), motions);
  ASSERT_EQ(b.size(), a.size());
  const control::Arm arm = control::readArm(control::defaultArmPath());
  for (size_t i = 0; i < a.size(); ++i) {
    // Counted from the job's first move: the streamed run asks `$$` and `$#` before it.
    EXPECT_EQ(a[i].line - a[0].line, b[i].line - b[0].line);
    for (int j = 0; j < 4; ++j) {
      EXPECT_EQ(a[i].joints_deg[j], b[i].joints_deg[j]) << "move " << i << " joint " << j;
      EXPECT_GE(a[i].joints_deg[j], arm.joints[j].min_rad * 180 / std::numbers::pi - 1e-9);
      EXPECT_LE(a[i].joints_deg[j], arm.joints[j].max_rad * 180 / std::numbers::pi + 1e-9);
    }
  }
  fs::remove(gcode);
}

TEST(WriteCli, PreflightFailureSendsNothing) {
  armsim::Simulator simulator(fastSimulator());
  simulator.start();
  // 1 m cells put the strokes far outside the arm's reach.
  const auto run = shufa("write " + kYong + " --cell-mm 1000 --dispatch tcp://127.0.0.1:" +
                         std::to_string(simulator.port()));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(lineCount(run.error), 1) << run.error;
  EXPECT_NE(run.error.find("preflight failed"), std::string::npos) << run.error;
  EXPECT_NE(run.error.find(" mm"), std::string::npos) << run.error;
  EXPECT_TRUE(simulator.log().empty());
}

TEST(WriteCli, PlanOnlyReportsTheJob) {
  const auto run = shufa("write " + kYong + " --style kai-bold --cell-mm 60 --at 20,10");
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_NE(run.output.find("5 strokes"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("preflight passed"), std::string::npos) << run.output;
}

TEST(WriteCli, BadUsageIsOneLineAndExitTwo) {
  for (const std::string& arguments : std::vector<std::string>{
           "write", "write " + kYong + " --gcode a --dispatch tcp://127.0.0.1:1",
           "write " + kYong + " --dispatch ftp://x", "write " + kYong + " --width wide",
           "write " + kYong + " --cell-mm -3", "write " + kYong + " --at 3", "write a b"}) {
    const auto run = shufa(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments;
    EXPECT_EQ(lineCount(run.error), 1) << arguments << ": " << run.error;
  }
}

TEST(WriteCli, UnreachableControllerFailsWithOneLine) {
  const auto run = shufa("write " + kYong + " --dispatch tcp://127.0.0.1:1 --timeout 2");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(lineCount(run.error), 1) << run.error;
  const auto missing = shufa("write /no/such.png --gcode /tmp/x.gcode");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(lineCount(missing.error), 1) << missing.error;
}

TEST(WriteCli, FirstMoveThroughTheBoardIsRefused) {
  // Powered on stretched out (all joints 0) the tip sits 134 mm beyond the board plane: the
  // controller's own first move would drag the pen through the board.
  armsim::SimulatorOptions options = fastSimulator();
  options.arm = control::readArm(control::defaultArmPath());
  options.arm.home_rad.assign(4, 0);
  armsim::Simulator simulator(options);
  simulator.start();
  const auto run =
      shufa("write " + kYong + " --dispatch tcp://127.0.0.1:" + std::to_string(simulator.port()));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(lineCount(run.error), 1) << run.error;
  EXPECT_NE(run.error.find("nothing sent"), std::string::npos) << run.error;
  EXPECT_NE(run.error.find("through the board"), std::string::npos) << run.error;
  EXPECT_TRUE(simulator.log().empty());
}

/// A 6-joint arm: the paper's shoulder and elbow, its wrist link split into three short
/// links (joints 4-6 rotate about parallel axes, so the numeric inverse has two joints to
/// spare), and a home pose that holds the pen off the board.
fs::path sixJointArmFile() {
  const fs::path path = fs::temp_directory_path() / "shufa-six-joint-arm.json";
  std::ofstream(path) << R"({
  "name": "six-joint", "description": "test arm: the paper's arm with a three-link wrist",
  "joints": [
    {"a_mm": 150, "alpha_deg": -90, "min_deg": -120, "max_deg": 120, "max_velocity_deg_s": 90, "max_acceleration_deg_s2": 360},
    {"a_mm": 375, "alpha_deg": 0, "min_deg": -90, "max_deg": 90, "max_velocity_deg_s": 60, "max_acceleration_deg_s2": 240},
    {"a_mm": 354, "alpha_deg": 0, "min_deg": -90, "max_deg": 90, "max_velocity_deg_s": 60, "max_acceleration_deg_s2": 240},
    {"a_mm": 95, "alpha_deg": 0, "min_deg": -45, "max_deg": 45, "max_velocity_deg_s": 120, "max_acceleration_deg_s2": 480},
    {"a_mm": 45, "alpha_deg": 0, "min_deg": -40, "max_deg": 40, "max_velocity_deg_s": 120, "max_acceleration_deg_s2": 480},
    {"a_mm": 35, "alpha_deg": 0, "min_deg": -35, "max_deg": 35, "max_velocity_deg_s": 120, "max_acceleration_deg_s2": 480}
  ],
  "home_deg": [0, -60, 90, -20, -5, -5],
  "pen": {"lift_mm": 15, "depth_mm": 1, "max_depth_mm": 8, "width_to_depth_mm": [[0.5, 0.2], [3, 1.5], [12, 7]]}
})";
  return path;
}

TEST(WriteCli, ASixJointArmIsPlannedCheckedAndWrittenEndToEnd) {
  const fs::path arm_file = sixJointArmFile();
  const control::Arm arm = control::readArm(arm_file.string());
  ASSERT_EQ(arm.joints.size(), 6u);
  const fs::path gcode = fs::temp_directory_path() / "shufa-six-joint.gcode";
  const auto planned =
      shufa("write " + kYong + " --arm " + arm_file.string() + " --gcode " + gcode.string());
  ASSERT_EQ(planned.exit_code, 0) << planned.error;
  const std::vector<std::string> lines = readLines(gcode);
  std::vector<std::string> moves;
  for (const auto& line : lines)
    if (line.rfind("G1 ", 0) == 0) moves.push_back(line);
  ASSERT_GT(moves.size(), 100u);
  for (const auto& move : moves) {
    for (const char* axis : {" X", " Y", " Z", " A", " B", " C"})
      ASSERT_NE(move.find(axis), std::string::npos) << move;
  }

  // A controller of six axes writes it; every joint stays inside its limits.
  armsim::SimulatorOptions options = fastSimulator();
  options.arm = arm;
  armsim::Simulator simulator(options);
  simulator.start();
  const auto run = shufa("write " + kYong + " --arm " + arm_file.string() +
                         " --dispatch tcp://127.0.0.1:" + std::to_string(simulator.port()));
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_NE(run.output.find("done"), std::string::npos) << run.output;
  const auto log = simulator.log();
  ASSERT_EQ(log.size(), moves.size());
  double wrist_travel_deg = 0;
  for (size_t i = 0; i < log.size(); ++i) {
    for (int j = 0; j < 6; ++j) {
      EXPECT_GE(log[i].joints_deg[j], arm.joints[j].min_rad * 180 / std::numbers::pi - 1e-9);
      EXPECT_LE(log[i].joints_deg[j], arm.joints[j].max_rad * 180 / std::numbers::pi + 1e-9);
    }
    if (i > 0) wrist_travel_deg += std::abs(log[i].joints_deg[5] - log[i - 1].joints_deg[5]);
  }
  EXPECT_GT(wrist_travel_deg, 1) << "joint 6 never moved: the job drove four joints only";

  // A controller of four axes cannot: refused before the first line, one line naming why.
  armsim::Simulator four_axes(fastSimulator());
  four_axes.start();
  const auto refused = shufa("write " + kYong + " --arm " + arm_file.string() +
                             " --dispatch tcp://127.0.0.1:" + std::to_string(four_axes.port()));
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_EQ(lineCount(refused.error), 1) << refused.error;
  EXPECT_NE(refused.error.find("axes"), std::string::npos) << refused.error;
  EXPECT_TRUE(four_axes.log().empty());
  fs::remove(gcode);
  fs::remove(arm_file);
}

TEST(WriteCli, ArmsimKilledMidJobFailsCleanly) {
  // The real shufa-armsim process, killed with SIGKILL while the job runs.
  const fs::path log = fs::temp_directory_path() / "shufa-write-killed.csv";
  fs::remove(log);
  test::Child armsim =
      test::Child::spawn({SHUFA_ARMSIM_BINARY, "--listen", "127.0.0.1:0", "--time-scale", "0.3",
                          "--log", log.string(), "--power-on", "home", "--settings", "arm"});
  const std::string banner = armsim.readLine(10);
  const size_t at = banner.find("tcp://");
  ASSERT_NE(at, std::string::npos) << banner;
  const fs::path err = fs::temp_directory_path() / "shufa-write-killed.err";
  const std::string url = banner.substr(at);
  const pid_t writer = ::fork();
  ASSERT_GE(writer, 0);
  if (writer == 0) {
    std::freopen(err.c_str(), "w", stderr);
    std::freopen("/dev/null", "w", stdout);
    ::execl(SHUFA_BINARY, SHUFA_BINARY, "write", kYong.c_str(), "--dispatch", url.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 200 && readLines(log).size() < 5; ++i) ::usleep(50'000);
  ASSERT_GE(readLines(log).size(), 5u);
  armsim.stop(SIGKILL);
  int status = 0;
  ::waitpid(writer, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream in(err);
  const std::string error((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(error.find("last acknowledged line"), std::string::npos) << error;
  EXPECT_NE(error.find("failed"), std::string::npos) << error;
  fs::remove(log);
  fs::remove(err);
}

TEST(WriteCli, StopBeforeStreamingSendsNothing) {
  // A stop that lands before streaming starts (Ctrl-C while connecting) cancels the job.
  armsim::Simulator simulator(fastSimulator());
  simulator.start();
  dispatch::Streamer streamer(
      dispatch::openTransport("tcp://127.0.0.1:" + std::to_string(simulator.port())));
  streamer.connect();
  streamer.stop();
  const auto result = streamer.stream({"G21 G90 G94", "G1 X1 Y1 Z1 A1 F600"});
  EXPECT_EQ(result.outcome, dispatch::Outcome::Cancelled);
  EXPECT_EQ(result.lines_sent, 0);
  EXPECT_TRUE(simulator.log().empty());
}

TEST(WriteCli, InterruptStopsTheArm) {
  armsim::SimulatorOptions options = fastSimulator();
  options.time_scale = 0.3;  // the job takes seconds
  armsim::Simulator simulator(options);
  simulator.start();
  const fs::path err = fs::temp_directory_path() / "shufa-write-interrupt.err";
  const std::string url = "tcp://127.0.0.1:" + std::to_string(simulator.port());
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::freopen(err.c_str(), "w", stderr);
    std::freopen("/dev/null", "w", stdout);
    ::execl(SHUFA_BINARY, SHUFA_BINARY, "write", kYong.c_str(), "--dispatch", url.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait until the arm moves, then interrupt as Ctrl-C does.
  for (int i = 0; i < 200 && simulator.log().size() < 5; ++i) ::usleep(50'000);
  ASSERT_GE(simulator.log().size(), 5u);
  ::kill(child, SIGINT);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream in(err);
  const std::string error((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(error.find("ancel"), std::string::npos) << error;
  const size_t executed = simulator.log().size();
  ::usleep(300'000);
  EXPECT_EQ(simulator.log().size(), executed);  // nothing moves after the stop
  EXPECT_LT(executed, 300u);                    // of about 400 moves
  fs::remove(err);
}

}  // namespace
}  // namespace shufa
