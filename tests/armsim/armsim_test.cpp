// shufa-armsim over real TCP on loopback: what it answers, how its buffers and planner behave
// under a streamer, its realtime commands, its binary, and its test hooks. Timing is checked
// on the simulated durations of the joint log; wall-clock bounds stay generous.
#include "armsim/simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <thread>

#include "armsim/grbl_client.hpp"

namespace shufa::armsim {
namespace {

using test::GrblClient;
using test::mposOf;
using test::stateOf;
using namespace std::chrono_literals;

const std::string kHalBanner = "GrblHAL 1.1f ['$' or '$HELP' for help]";
const std::string kGrblBanner = "Grbl 1.1h ['$' for help]";

SimulatorOptions optionsWith(double time_scale) {
  SimulatorOptions options;
  options.time_scale = time_scale;
  // The shipped paper-4dof arm, powered on at 0 so that positions read as the moves sent.
  options.arm = control::readArm(control::defaultArmPath());
  options.arm.home_rad.assign(4, 0);
  options.power_on = "home";  // these tests predate the power-on mode: soft limits on
  options.settings = "arm";
  return options;
}

std::unique_ptr<Simulator> started(SimulatorOptions options) {
  auto simulator = std::make_unique<Simulator>(std::move(options));
  simulator->start();
  return simulator;
}

/// A connected client that has read the banner.
std::unique_ptr<GrblClient> connected(const Simulator& simulator) {
  auto client = std::make_unique<GrblClient>(simulator.port());
  const auto banner = client->readLine();
  EXPECT_TRUE(banner && (*banner == kHalBanner || *banner == kGrblBanner));
  return client;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Polls `?` until the state is `state` or the time is up; returns the last report.
std::string waitForState(GrblClient& client, const std::string& state, double timeout_s = 5) {
  const auto start = std::chrono::steady_clock::now();
  std::string report;
  do {
    report = client.status();
    if (stateOf(report) == state) break;
    std::this_thread::sleep_for(5ms);
  } while (secondsSince(start) < timeout_s);
  return report;
}

// ---- greeting and build info -----------------------------------------------------------------

TEST(ArmsimGreeting, SendsTheBannerOfItsFlavor) {
  auto hal = started(optionsWith(0));
  GrblClient hal_client(hal->port());
  EXPECT_EQ(hal_client.readLine(), kHalBanner);

  SimulatorOptions grbl_options = optionsWith(0);
  grbl_options.flavor = "grbl";
  auto grbl = started(grbl_options);
  GrblClient grbl_client(grbl->port());
  EXPECT_EQ(grbl_client.readLine(), kGrblBanner);
}

TEST(ArmsimGreeting, BuildInfoReportsTheBuffers) {
  SimulatorOptions options = optionsWith(0);
  options.rx_buffer_bytes = 1024;
  options.planner_blocks = 100;
  auto simulator = started(options);
  auto client = connected(*simulator);
  EXPECT_EQ(client->command("$I"),
            (std::vector<std::string>{"[VER:1.1f.20240101:]", "[OPT:VNML+,100,1024,4,0]",
                                      "[AXS:4:XYZA]", "[FIRMWARE:shufa-armsim]", "ok"}));

  SimulatorOptions grbl_options = optionsWith(0);
  grbl_options.flavor = "grbl";
  grbl_options.rx_buffer_bytes = 128;
  grbl_options.planner_blocks = 15;
  auto grbl = started(grbl_options);
  auto grbl_client = connected(*grbl);
  EXPECT_EQ(grbl_client->command("$I"),
            (std::vector<std::string>{"[VER:1.1h.20190830:]", "[OPT:V,15,128]", "ok"}));
}

TEST(ArmsimGreeting, ASixJointArmIsASixAxisGrblHal) {
  SimulatorOptions options = optionsWith(0);
  control::Joint wrist = options.arm.joints.back();
  options.arm.joints.push_back(wrist);
  options.arm.joints.push_back(wrist);
  options.arm.home_rad.assign(6, 0);
  auto simulator = started(options);
  auto client = connected(*simulator);
  EXPECT_EQ(client->command("$I"),
            (std::vector<std::string>{"[VER:1.1f.20240101:]", "[OPT:VNML+,100,1024,6,0]",
                                      "[AXS:6:XYZABC]", "[FIRMWARE:shufa-armsim]", "ok"}));
  EXPECT_EQ(client->answer("G1 B10 C-5 F600"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(simulator->position_deg(), (Joints{0, 0, 0, 0, 10, -5}));
  const auto report = client->command("?");
  ASSERT_FALSE(report.empty());
  EXPECT_NE(report.front().find("MPos:0.000,0.000,0.000,0.000,10.000,-5.000"), std::string::npos)
      << report.front();
  EXPECT_EQ(client->answer("G1 B60 F600"), "ALARM:2");  // past joint 5's soft limit (45)
  // A four-joint arm's grblHAL knows B as a word and reports it unused (error:36).
  auto four = started(optionsWith(0));
  auto four_client = connected(*four);
  EXPECT_EQ(four_client->answer("G1 B10 F600"), "error:36");
}

TEST(ArmsimGreeting, SettingsAndModesComeFromTheArmAndTheParser) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  const auto settings = client->command("$$");
  auto has = [&](const std::string& line) {
    return std::find(settings.begin(), settings.end(), line) != settings.end();
  };
  EXPECT_TRUE(has("$20=1"));          // soft limits on
  EXPECT_TRUE(has("$110=5400.000"));  // joint 1: 90 deg/s
  EXPECT_TRUE(has("$113=7200.000"));  // joint 4: 120 deg/s
  EXPECT_TRUE(has("$130=240.000"));   // joint 1: -120..120 deg
  EXPECT_EQ(settings.back(), "ok");
  EXPECT_EQ(client->answer("G93 G91 G1"), "ok");
  const auto modes = client->command("$G");
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_NE(modes[0].find("G1 "), std::string::npos) << modes[0];
  EXPECT_NE(modes[0].find("G91"), std::string::npos) << modes[0];
  EXPECT_NE(modes[0].find("G93"), std::string::npos) << modes[0];
  EXPECT_EQ(client->answer("$H"), "error:5");  // no homing switches
  EXPECT_EQ(client->answer("$Q"), "error:3");
  EXPECT_EQ(client->answer("$X"), "ok");
}

// ---- G-code ----------------------------------------------------------------------------------

TEST(ArmsimGcode, InverseTimeBlocksLastSixtyOverF) {
  auto simulator = started(optionsWith(0.05));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G21 G90 G93"), "ok");
  EXPECT_EQ(client->answer("G1 X2 Y1 F60"), "ok");
  EXPECT_EQ(client->answer("G1 X4 Y0 F60"), "ok");
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(client->answer("G4 P0"), "ok");  // waits for the planner to empty
  const double wall_s = secondsSince(start);
  EXPECT_GT(wall_s, 0.05);  // 2 simulated seconds at 0.05: about 0.1 s
  EXPECT_LT(wall_s, 3.0);
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 2u);
  EXPECT_EQ(moves[0].line, 2);
  EXPECT_EQ(moves[1].line, 3);
  // 60/F = 1 s at cruise, plus the ramps: from rest up to v = sqrt(5) deg/s, then on at full
  // speed (the 37 degree turn allows more), then down to rest. Each ramp takes v/a and
  // covers v^2/2a, so each block lasts 1 + v/(2a), a = min over axes of a_j / |u_j|.
  const double v = std::sqrt(5.0), a = std::min(360 * v / 2, 240 * v / 1);
  EXPECT_NEAR(moves[0].duration_s, 1 + v / (2 * a), 1e-9);
  EXPECT_NEAR(moves[1].duration_s, 1 + v / (2 * a), 1e-9);
  EXPECT_EQ(moves[0].joints_deg, (armsim::Joints{2, 1, 0, 0}));
  EXPECT_EQ(moves[1].joints_deg, (armsim::Joints{4, 0, 0, 0}));
}

TEST(ArmsimGcode, InverseTimeNeedsAFeedOnEveryMove) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G93"), "ok");
  EXPECT_EQ(client->answer("G1 X5"), "error:22");
  EXPECT_EQ(client->answer("G1 X5 F60"), "ok");
  EXPECT_EQ(client->answer("G1 X6"), "error:22");  // F is not modal in G93
  EXPECT_EQ(client->answer("G0 X1"), "ok");        // rapids need no F
  EXPECT_EQ(client->answer("G94"), "ok");
  EXPECT_EQ(client->answer("G1 X2"), "error:22");  // GRBL: F undefined after G93 -> G94
  EXPECT_EQ(client->answer("G1 X2 F600"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(simulator->log().size(), 3u);
}

TEST(ArmsimGcode, AxisMaxRatesClampFastBlocks) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  // Each block from rest to rest (G4 P0 waits): L/v at cruise plus v/a for the two ramps.
  EXPECT_EQ(client->answer("G1 X90 F100000"), "ok");  // joint 1: 90 deg/s at most
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(client->answer("G0 Y60"), "ok");  // joint 2: 60 deg/s
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(client->answer("G1 Z30 F600"), "ok");  // 10 deg/s asked: feed-limited
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(client->answer("G93 G1 A40 F600"), "ok");  // 0.1 s asked, joint 4: 120 deg/s
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 4u);
  EXPECT_NEAR(moves[0].duration_s, 90.0 / 90 + 90.0 / 360, 1e-9);
  EXPECT_NEAR(moves[1].duration_s, 60.0 / 60 + 60.0 / 240, 1e-9);
  EXPECT_NEAR(moves[2].duration_s, 30.0 / 10 + 10.0 / 240, 1e-9);
  EXPECT_NEAR(moves[3].duration_s, 40.0 / 120 + 120.0 / 480, 1e-9);
  EXPECT_EQ(simulator->position_deg(), (armsim::Joints{90, 60, 30, 40}));
}

TEST(ArmsimGcode, AnswersErrorsAsGrblHal) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 F600"), "ok");  // modal feed, no motion
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"G1 B10", "error:36"},
      {"G1 X1 Q3", "error:36"},
      {"G1 X1 P2", "error:36"},
      {"G1 X1 X2", "error:25"},
      {"G0 G1 X1", "error:21"},
      {"G90 G91", "error:21"},
      {"G20", "error:20"},
      {"G5 X1", "error:20"},
      {"M99", "error:20"},
      {"G4", "error:28"},
      {"G80 X1", "error:31"},
      {"1", "error:1"},
      {"G1 X", "error:2"},
      {"G1 X-", "error:2"},
      {"G1 X1..2", "error:1"},
      {"F-5", "error:4"},
      {"N99999999 X1", "error:27"},
      {std::string(3000, 'X'), "error:11"},  // longer than the line buffer (and RX)
      {"", "ok"},
      {"(only a comment)", "ok"},
      {"g0 x1 ; lower case", "ok"},
      {"N10 G0 X0 (back)", "ok"},
      {"G4 P0.01", "ok"}};
  for (const auto& [line, expected] : cases) EXPECT_EQ(client->answer(line), expected) << line;
  client->send("G0 X1\r\n");  // \r\n is one line end: one answer
  EXPECT_EQ(client->readAnswer().back(), "ok");
  EXPECT_EQ(client->answer("$I", 5), "ok");
}

TEST(ArmsimGcode, GrblFlavorHasThreeAxesAndKnowsFewerWords) {
  SimulatorOptions options = optionsWith(0);
  options.flavor = "grbl";
  auto simulator = started(options);
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 A10 F600"), "error:20");
  EXPECT_EQ(client->answer("G1 X1 Q3"), "error:20");
  EXPECT_EQ(client->answer("G1 X1 F600"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const std::string report = client->status();
  EXPECT_EQ(mposOf(report), (std::vector<double>{1, 0, 0})) << report;
}

// ---- soft limits and reset -------------------------------------------------------------------

TEST(ArmsimSoftLimits, AlarmLocksOutUntilResetAndUnlock) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 X10 F6000"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(client->command("G1 X130"), std::vector<std::string>{"ALARM:2"});  // joint 1: 120
  EXPECT_EQ(client->readLine(), "[MSG:Reset to continue]");
  EXPECT_EQ(client->answer("G1 X0"), "error:9");
  EXPECT_EQ(client->answer("$X"), "error:9");  // a reset first
  EXPECT_EQ(stateOf(client->status()), "Alarm");
  client->send("\x18");
  EXPECT_EQ(client->readLine(), "");
  EXPECT_EQ(client->readLine(), kHalBanner);
  EXPECT_EQ(client->readLine(), "[MSG:'$H'|'$X' to unlock]");
  EXPECT_EQ(client->answer("G1 X0 F600"), "error:9");
  EXPECT_EQ(client->command("$X"), (std::vector<std::string>{"[MSG:Caution: Unlocked]", "ok"}));
  EXPECT_EQ(client->answer("G1 X120 F6000"), "ok");  // the limit itself is inside
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const std::string report = client->status();
  EXPECT_EQ(stateOf(report), "Idle");
  EXPECT_EQ(mposOf(report), (std::vector<double>{120, 0, 0, 0}));
}

TEST(ArmsimSoftLimits, AlarmStopsMotionAndFlushesThePlanner) {
  auto simulator = started(optionsWith(1));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 X10 F60"), "ok");  // 10 s
  EXPECT_EQ(client->answer("G1 X20"), "ok");
  EXPECT_EQ(client->answer("G1 Y-100"), "ALARM:2");
  const auto stopped = mposOf(client->status());
  ASSERT_EQ(stopped.size(), 4u);
  EXPECT_LT(stopped[0], 10);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(mposOf(client->status()), stopped);
  EXPECT_TRUE(simulator->log().empty());
}

TEST(ArmsimReset, SoftResetMidMotionStopsAndAlarms) {
  auto simulator = started(optionsWith(1));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G91 G1 X20 F600"), "ok");  // 2 s
  std::this_thread::sleep_for(200ms);
  client->send("\x18");
  EXPECT_EQ(client->readLine(), "ALARM:3");
  EXPECT_EQ(client->readLine(), "");
  EXPECT_EQ(client->readLine(), kHalBanner);
  EXPECT_EQ(client->readLine(), "[MSG:'$H'|'$X' to unlock]");
  const std::string report = client->status();
  EXPECT_EQ(stateOf(report), "Alarm");
  const auto stopped = mposOf(report);
  ASSERT_EQ(stopped.size(), 4u);
  EXPECT_GT(stopped[0], 0);
  EXPECT_LT(stopped[0], 20);
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(mposOf(client->status()), stopped);
  EXPECT_TRUE(simulator->log().empty());  // the interrupted block is not logged
  EXPECT_EQ(client->answer("G1 X0"), "error:9");
  EXPECT_EQ(client->answer("$X"), "ok");
  EXPECT_EQ(client->status(), client->status());  // idle: nothing moves
  EXPECT_EQ(mposOf(client->status()), stopped);
  // The parser starts over: G90, G0, F undefined; line numbers count from 1 again.
  EXPECT_EQ(client->answer("G1 X1"), "error:22");
  EXPECT_EQ(client->answer("X1"), "ok");
  EXPECT_EQ(client->answer("G4 P0", 10), "ok");
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 1u);
  EXPECT_EQ(moves[0].line, 4);  // G1 X0, $X, G1 X1, X1
  EXPECT_EQ(moves[0].joints_deg[0], 1);
}

// ---- streaming -------------------------------------------------------------------------------

// Never a zero-length move (GRBL's planner drops those): every line is one logged block.
double zigzagX(size_t i) { return (i % 2) * 2.0 + i * 0.01 + 1; }
double zigzagY(size_t i) { return (i + 1) * 0.05; }

std::vector<std::string> zigzag(int count) {
  std::vector<std::string> lines;
  for (int i = 0; i < count; ++i) {
    char line[64];
    std::snprintf(line, sizeof line, "G1 X%.3f Y%.3f F600", zigzagX(i), zigzagY(i));
    lines.push_back(line);
  }
  return lines;
}

SimulatorOptions smallGrbl(double time_scale) {
  SimulatorOptions options = optionsWith(time_scale);
  options.rx_buffer_bytes = 128;
  options.planner_blocks = 15;
  return options;
}

TEST(ArmsimStreaming, FloodWithoutFlowControlLosesLines) {
  auto simulator = started(smallGrbl(0.05));  // each block 0.2 s simulated, 10 ms wall
  auto client = connected(*simulator);
  const auto program = zigzag(60);
  // Line after line as fast as a wire would take them, never waiting for an ok: once the
  // planner is full, RX fills and GRBL drops what comes, cutting lines into pieces.
  for (const auto& line : program) {
    client->send(line + "\n");
    std::this_thread::sleep_for(1ms);
  }
  int oks = 0, errors = 0;
  while (auto line = client->readLine(1.0)) {  // until a second of silence
    oks += *line == "ok";
    errors += line->rfind("error:", 0) == 0;
  }
  EXPECT_LT(oks, 60);
  const auto moves = simulator->log();
  bool executed_as_sent = moves.size() == program.size();
  for (size_t i = 0; executed_as_sent && i < moves.size(); ++i)
    executed_as_sent = std::abs(moves[i].joints_deg[0] - zigzagX(i)) < 1e-6 &&
                       std::abs(moves[i].joints_deg[1] - zigzagY(i)) < 1e-6;
  EXPECT_FALSE(executed_as_sent) << oks << " ok, " << errors << " errors";
  RecordProperty("errors", errors);
}

TEST(ArmsimStreaming, CharacterCountingDeliversEveryLine) {
  auto simulator = started(smallGrbl(0.05));
  auto client = connected(*simulator);
  const auto program = zigzag(60);
  constexpr size_t kRxBytes = 127;  // the 128-byte buffer holds 127
  std::deque<size_t> in_flight;
  size_t in_flight_bytes = 0, next = 0, max_in_flight = 0;
  int oks = 0;
  while (oks < static_cast<int>(program.size())) {
    while (next < program.size() && in_flight_bytes + program[next].size() + 1 <= kRxBytes) {
      client->send(program[next] + "\n");
      in_flight.push_back(program[next].size() + 1);
      in_flight_bytes += in_flight.back();
      max_in_flight = std::max(max_in_flight, in_flight.size());
      ++next;
    }
    const auto line = client->readLine(5);
    ASSERT_TRUE(line) << "no answer after " << oks << " oks";
    ASSERT_EQ(*line, "ok") << "line " << oks + 1;
    ++oks;
    in_flight_bytes -= in_flight.front();
    in_flight.pop_front();
  }
  EXPECT_GT(max_in_flight, 1u);
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), program.size());
  for (size_t i = 0; i < moves.size(); ++i) {
    EXPECT_EQ(moves[i].line, static_cast<long>(i + 1));
    EXPECT_NEAR(moves[i].joints_deg[0], zigzagX(i), 1e-9);
    EXPECT_NEAR(moves[i].joints_deg[1], zigzagY(i), 1e-9);
  }
}

TEST(ArmsimStreaming, InstantTimeScaleRunsAThousandLines) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  const auto program = zigzag(1000);
  size_t sent = 0, acked = 0, in_flight_bytes = 0;
  std::deque<size_t> in_flight;
  while (acked < program.size()) {
    while (sent < program.size() && in_flight_bytes + program[sent].size() + 1 <= 1023) {
      client->send(program[sent] + "\n");
      in_flight.push_back(program[sent].size() + 1);
      in_flight_bytes += in_flight.back();
      ++sent;
    }
    ASSERT_EQ(client->readLine(), "ok");
    in_flight_bytes -= in_flight.front();
    in_flight.pop_front();
    ++acked;
  }
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(simulator->log().size(), program.size());
}

// ---- realtime commands -----------------------------------------------------------------------

TEST(ArmsimRealtime, StatusMidMotionShowsRunAndAnIntermediatePosition) {
  auto simulator = started(optionsWith(1));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 X20 F600"), "ok");  // 2 s
  std::this_thread::sleep_for(300ms);
  const std::string report = client->status();
  EXPECT_EQ(stateOf(report), "Run") << report;
  const auto position = mposOf(report);
  ASSERT_EQ(position.size(), 4u) << report;
  EXPECT_GT(position[0], 0.5);
  EXPECT_LT(position[0], 19.5);
  EXPECT_NE(report.find("|Bf:99,1023|"), std::string::npos) << report;
  EXPECT_NE(report.find("|FS:600,0"), std::string::npos) << report;
  const auto now = simulator->position_deg();
  EXPECT_GE(now[0], position[0]);
  client->send("\x18");  // done: no need to wait for the block
}

TEST(ArmsimRealtime, FeedHoldFreezesAndResumeCompletes) {
  auto simulator = started(optionsWith(0.25));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 X20 F300"), "ok");  // 4 s simulated, 1 s wall
  std::this_thread::sleep_for(150ms);
  client->send("!");
  const std::string held = waitForState(*client, "Hold:0");
  ASSERT_EQ(stateOf(held), "Hold:0") << held;
  const auto frozen = mposOf(held);
  ASSERT_EQ(frozen.size(), 4u);
  EXPECT_GT(frozen[0], 0);
  EXPECT_LT(frozen[0], 20);
  std::this_thread::sleep_for(150ms);
  const std::string still = client->status();
  EXPECT_EQ(stateOf(still), "Hold:0");
  EXPECT_EQ(mposOf(still), frozen);
  EXPECT_NE(still.find("|FS:0,0"), std::string::npos) << still;
  client->send("~");
  EXPECT_EQ(stateOf(client->status()), "Run");
  EXPECT_EQ(client->answer("G4 P0", 10), "ok");
  EXPECT_EQ(simulator->position_deg(), (armsim::Joints{20, 0, 0, 0}));
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 1u);
  // Time in motion, the hold not counted: 20 deg at 5 deg/s, plus 5/360 s for the ramps.
  EXPECT_NEAR(moves[0].duration_s, 4.0 + 5.0 / 360, 1e-9);
}

TEST(ArmsimRealtime, ResumeDuringTheDecelerationIsIgnored) {
  auto simulator = started(optionsWith(1));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G1 X100 F5400"), "ok");  // 90 deg/s: 0.25 s to stop at 360 deg/s²
  std::this_thread::sleep_for(100ms);
  client->send("!~");  // GRBL resumes only a completed hold
  const std::string decelerating = client->status();
  EXPECT_EQ(stateOf(decelerating), "Hold:1") << decelerating;
  const std::string held = waitForState(*client, "Hold:0");
  EXPECT_EQ(stateOf(held), "Hold:0") << held;
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(stateOf(client->status()), "Hold:0");
  client->send("\x18");  // from a completed hold: no alarm
  EXPECT_EQ(client->readLine(), "");
  EXPECT_EQ(client->readLine(), kHalBanner);
  EXPECT_EQ(stateOf(client->status()), "Idle");
}

TEST(ArmsimRealtime, HoldWhileIdleQueuesUntilResume) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  client->send("!");
  EXPECT_EQ(stateOf(client->status()), "Hold:0");
  EXPECT_EQ(client->answer("G0 X5"), "ok");  // planned, not started
  std::this_thread::sleep_for(50ms);
  const std::string report = client->status();
  EXPECT_EQ(stateOf(report), "Hold:0");
  EXPECT_EQ(mposOf(report), (std::vector<double>{0, 0, 0, 0}));
  EXPECT_NE(report.find("|Bf:99,"), std::string::npos) << report;
  client->send("~");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(simulator->position_deg()[0], 5);
}

TEST(ArmsimRealtime, JogRunsAndJogCancelStopsIt) {
  auto simulator = started(optionsWith(1));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("$J=X5"), "error:22");             // a jog needs F
  EXPECT_EQ(client->answer("$J=G91 X500 F600"), "error:15");  // beyond the soft limit
  EXPECT_EQ(client->answer("$J=G1 X5 F600"), "error:16");
  EXPECT_EQ(client->answer("$J=G91 X10 F600"), "ok");  // 1 s
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(stateOf(client->status()), "Jog");
  EXPECT_EQ(client->answer("G0 X1"), "error:9");  // no G-code while jogging
  client->send("\x85");
  const std::string report = client->status();
  EXPECT_EQ(stateOf(report), "Idle") << report;
  const auto position = mposOf(report);
  ASSERT_EQ(position.size(), 4u);
  EXPECT_GT(position[0], 0);
  EXPECT_LT(position[0], 10);
  EXPECT_TRUE(simulator->log().empty());
}

// ---- power-up, work coordinates, settings, homing (as a real controller) -----------------------

/// The shipped arm as a real board powers it up: position 0, firmware rates, no soft limits.
SimulatorOptions poweredUp(double time_scale) {
  SimulatorOptions options;
  options.time_scale = time_scale;
  options.arm = control::readArm(control::defaultArmPath());
  return options;
}

// The arm file's degrees pass through radians: equal to within rounding.
void expectJoints(const armsim::Joints& actual, const armsim::Joints& expected) {
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(actual[j], expected[j], 1e-9) << "joint " << j + 1;
}

std::string field(const std::string& report, const std::string& name) {
  const size_t at = report.find("|" + name + ":");
  if (at == std::string::npos) return {};
  const size_t start = at + name.size() + 2;
  return report.substr(start, report.find_first_of("|>", start) - start);
}

TEST(ArmsimPowerUp, CountsFromZeroWithTheArmAtHomeAndTheFirmwaresRates) {
  auto simulator = started(poweredUp(0));
  auto client = connected(*simulator);
  const std::string report = client->status();
  EXPECT_EQ(field(report, "MPos"), "0.000,0.000,0.000,0.000") << report;
  EXPECT_EQ(field(report, "WCO"), "0.000,0.000,0.000,0.000") << report;  // the first report
  // The arm itself rests at its home pose (the arm file's home_deg).
  expectJoints(simulator->position_deg(), {0, -60, 90, -30});
  const auto settings = client->command("$$");
  for (const char* expected : {"$20=0", "$22=0", "$110=500.000", "$113=500.000", "$120=10.000"})
    EXPECT_NE(std::find(settings.begin(), settings.end(), expected), settings.end()) << expected;
}

TEST(ArmsimPowerUp, G10L20DeclaresThePoseAndJobsRunInWorkCoordinates) {
  auto simulator = started(poweredUp(0));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G10 L20 P1 X0 Y-60 Z90 A-30"), "ok");
  // WCO = MPos - WPos: 0 - (0, -60, 90, -30); reported at once after the change.
  EXPECT_EQ(field(client->status(), "WCO"), "0.000,60.000,-90.000,30.000");
  const auto parameters = client->command("$#");
  EXPECT_EQ(parameters.front(), "[G54:0.000,60.000,-90.000,30.000]");
  EXPECT_NE(std::find(parameters.begin(), parameters.end(), "[G92:0.000,0.000,0.000,0.000]"),
            parameters.end());
  EXPECT_TRUE(simulator->log().empty());  // declaring moves nothing
  EXPECT_EQ(client->answer("G1 X5 Y-50 F6000"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 1u);
  expectJoints(moves[0].joints_deg, {5, -50, 90, -30});  // the real joints
  EXPECT_EQ(field(client->status(), "MPos"), "5.000,10.000,0.000,0.000");
  // $10 bit 0 clear: the reports carry WPos instead.
  EXPECT_EQ(client->answer("$10=2"), "ok");
  EXPECT_EQ(field(client->status(), "WPos"), "5.000,-50.000,90.000,-30.000");
  // G92 shifts it further; G92.1 takes that back.
  EXPECT_EQ(client->answer("G92 X0"), "ok");
  EXPECT_EQ(field(client->status(), "WPos"), "0.000,-50.000,90.000,-30.000");
  EXPECT_EQ(client->answer("G92.1"), "ok");
  EXPECT_EQ(field(client->status(), "WPos"), "5.000,-50.000,90.000,-30.000");
  // G53 moves in machine coordinates.
  EXPECT_EQ(client->answer("G53 G1 X0 F6000"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  EXPECT_EQ(field(client->status(), "WPos"), "0.000,-50.000,90.000,-30.000");
}

TEST(ArmsimPowerUp, CoordinateCommandsAreCheckedAsGrblChecksThem) {
  auto simulator = started(poweredUp(0));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G10 L20 X1"), "error:28");     // no P
  EXPECT_EQ(client->answer("G10 L3 P1 X1"), "error:20");   // L3 is not a G10 form
  EXPECT_EQ(client->answer("G10 L20 P2 X1"), "error:20");  // only G54 is modelled
  EXPECT_EQ(client->answer("G10 L20 P1"), "error:26");     // no axis words
  EXPECT_EQ(client->answer("G92"), "error:26");
  EXPECT_EQ(client->answer("G1 L2 X1 F60"), "error:36");     // L without G10
  EXPECT_EQ(client->answer("G10 L2 P1 X1 Y2 Z3 A4"), "ok");  // L2: the offsets themselves
  EXPECT_EQ(client->command("$#").front(), "[G54:1.000,2.000,3.000,4.000]");
}

TEST(ArmsimPowerUp, RateSettingsAreWrittenAndApplied) {
  auto simulator = started(poweredUp(0));
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("$110=60"), "ok");  // 1 degree per second
  EXPECT_EQ(client->answer("$120=240"), "ok");
  EXPECT_EQ(client->answer("$110=-5"), "error:4");
  EXPECT_EQ(client->answer("$110=x"), "error:2");
  EXPECT_EQ(client->answer("$5=1"), "error:3");    // fixed here
  EXPECT_EQ(client->answer("$114=1"), "error:3");  // no fifth axis
  const auto settings = client->command("$$");
  EXPECT_NE(std::find(settings.begin(), settings.end(), "$110=60.000"), settings.end());
  EXPECT_NE(std::find(settings.begin(), settings.end(), "$120=240.000"), settings.end());
  EXPECT_EQ(client->answer("G93 G1 X10 F600"), "ok");  // 0.1 s asked, 10 s allowed
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 1u);
  EXPECT_NEAR(moves[0].duration_s, 10.0 + 1.0 / 240, 1e-9);  // 1 deg/s, ramps at 240 deg/s^2
  // Kept over a soft reset, as GRBL keeps its settings in EEPROM.
  client->send("\x18");
  ASSERT_EQ(client->readLine(), "");
  ASSERT_TRUE(client->readLine());
  const auto after = client->command("$$");
  EXPECT_NE(std::find(after.begin(), after.end(), "$110=60.000"), after.end());
}

TEST(ArmsimPowerUp, WithoutSoftLimitsTheEndStopsRaiseAlarmOne) {
  auto simulator = started(poweredUp(0));
  auto client = connected(*simulator);
  // The arm rests at A = -30; A +80 takes it to 50, past its 45 degree end stop.
  EXPECT_EQ(client->answer("$J=G91 A80 F600"), "ALARM:1");
  EXPECT_EQ(stateOf(client->status()), "Alarm");
  client->send("\x18");
  ASSERT_EQ(client->readLine(), "");
  ASSERT_TRUE(client->readLine());
  EXPECT_EQ(client->readLine(), "[MSG:'$H'|'$X' to unlock]");
  EXPECT_EQ(client->command("$X"), (std::vector<std::string>{"[MSG:Caution: Unlocked]", "ok"}));
  EXPECT_EQ(client->answer("G1 A80 F600"), "ALARM:1");
  EXPECT_TRUE(simulator->log().empty());
  EXPECT_NEAR(simulator->position_deg()[3], -30, 1e-9);
}

TEST(ArmsimPowerUp, HomingSwitchesLockItUntilHomed) {
  SimulatorOptions options = poweredUp(0.01);
  options.homing = true;
  auto simulator = started(options);
  auto client = connected(*simulator);
  EXPECT_EQ(client->readLine(), "[MSG:'$H'|'$X' to unlock]");
  EXPECT_EQ(stateOf(client->status()), "Alarm");
  EXPECT_EQ(client->answer("G1 X1 F600"), "error:9");
  const auto settings = client->command("$$");
  EXPECT_NE(std::find(settings.begin(), settings.end(), "$22=1"), settings.end());
  EXPECT_EQ(client->answer("$H", 30), "ok");
  const std::string homed = client->status();
  EXPECT_EQ(stateOf(homed), "Idle");
  EXPECT_EQ(field(homed, "MPos"), "0.000,-60.000,90.000,-30.000");  // calibrated: the true pose
  // Now soft limits hold: a jog past J4's 45 degrees is refused, not an alarm.
  EXPECT_EQ(client->answer("$J=G91 A80 F600"), "error:15");
  EXPECT_EQ(client->answer("G1 A80 F600"), "ALARM:2");
}

// ---- the binary ------------------------------------------------------------------------------

TEST(ArmsimBinary, ListensOnAFreePortAndServes) {
  auto child = test::Child::spawn(
      {SHUFA_ARMSIM_BINARY, "--listen", "127.0.0.1:0", "--time-scale", "0", "--flavor", "grbl"});
  const std::string first = child.readLine(10);
  const std::string prefix = "shufa-armsim listening on tcp://127.0.0.1:";
  ASSERT_EQ(first.rfind(prefix, 0), 0u) << first;
  const int port = std::stoi(first.substr(prefix.size()));
  EXPECT_GT(port, 0);
  {
    GrblClient client(port);
    EXPECT_EQ(client.readLine(), kGrblBanner);
    EXPECT_EQ(client.command("$I"),
              (std::vector<std::string>{"[VER:1.1h.20190830:]", "[OPT:V,15,128]", "ok"}));
    EXPECT_EQ(client.answer("G1 X1 F600"), "ok");
  }
  EXPECT_EQ(child.stop(SIGTERM), 0);
}

struct BinaryRun {
  int exit_code = -1;
  std::string stderr_text;
};

BinaryRun runBinary(const std::string& arguments) {
  const std::string command =
      std::string(SHUFA_ARMSIM_BINARY) + " " + arguments + " 2>&1 >/dev/null";
  BinaryRun run;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char buffer[4096];
    while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) run.stderr_text.append(buffer, n);
    const int status = ::pclose(pipe);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  return run;
}

TEST(ArmsimBinary, BadFlagsExitTwoWithOneLine) {
  for (const std::string arguments :
       {"--bogus", "--time-scale abc", "--time-scale -1", "--listen nohost", "--listen :80",
        "--listen 127.0.0.1:70000", "--flavor marlin", "--rx-buffer 1", "--planner-blocks x",
        "--arm /nonexistent/arm.json", "--listen", "stray"}) {
    const BinaryRun run = runBinary(arguments);
    EXPECT_EQ(run.exit_code, 2) << arguments;
    EXPECT_EQ(std::count(run.stderr_text.begin(), run.stderr_text.end(), '\n'), 1)
        << arguments << ": " << run.stderr_text;
    EXPECT_EQ(run.stderr_text.rfind("shufa-armsim: ", 0), 0u) << run.stderr_text;
  }
}

// ---- robustness ------------------------------------------------------------------------------

TEST(ArmsimRobustness, GarbageBytesDoNotCrashIt) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  std::mt19937 random(7);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int chunk = 0; chunk < 50; ++chunk) {
    std::string garbage(4096, '\0');
    for (char& c : garbage) c = static_cast<char>(byte(random));
    client->send(garbage);
    while (client->readLine(0.001)) {
    }
  }
  client->send("\x18");
  client->send("\n$I\n");
  bool answered = false;
  while (auto line = client->readLine(5)) {
    if (line->rfind("[FIRMWARE:shufa-armsim]", 0) == 0) answered = true;
    if (answered && *line == "ok") break;
  }
  EXPECT_TRUE(answered);
  EXPECT_FALSE(client->status().empty());
  (void)simulator->position_deg();
}

// ---- test hooks ------------------------------------------------------------------------------

TEST(ArmsimHooks, DropClientClosesTheConnectionAndAllowsANewOne) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  simulator->dropClient();
  EXPECT_TRUE(client->closedByPeer(2));
  auto again = connected(*simulator);
  EXPECT_EQ(again->answer("$I"), "ok");
}

TEST(ArmsimHooks, StalledControllerAnswersNothingUntilReleased) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  simulator->setStalled(true);
  client->send("$I\n?");
  EXPECT_FALSE(client->readLine(0.3));
  simulator->setStalled(false);
  const auto lines = client->readAnswer();
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back(), "ok");
  EXPECT_FALSE(client->status().empty());
}

TEST(ArmsimHooks, InjectedErrorReplacesTheLine) {
  auto simulator = started(optionsWith(0));
  auto client = connected(*simulator);
  simulator->injectError(2, 25);
  EXPECT_EQ(client->answer("G1 X1 F600"), "ok");
  EXPECT_EQ(client->answer("G1 X2"), "error:25");
  EXPECT_EQ(client->answer("G1 X3"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  const auto moves = simulator->log();
  ASSERT_EQ(moves.size(), 2u);
  EXPECT_EQ(moves[0].line, 1);
  EXPECT_EQ(moves[1].line, 3);
  EXPECT_EQ(moves[1].joints_deg[0], 3);
}

TEST(ArmsimHooks, SecondClientIsRefusedWithAMessage) {
  auto simulator = started(optionsWith(0));
  auto first = connected(*simulator);
  GrblClient second(simulator->port());
  EXPECT_EQ(second.readLine(), "[MSG:shufa-armsim is busy: one client at a time]");
  EXPECT_TRUE(second.closedByPeer(2));
  EXPECT_EQ(first->answer("$I"), "ok");
}

// ---- the joint log and the lifecycle ---------------------------------------------------------

TEST(ArmsimLog, FileHasEveryExecutedMove) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("shufa_armsim_log_" + std::to_string(::getpid()) + ".csv");
  SimulatorOptions options = optionsWith(0);
  options.log_path = path.string();
  auto simulator = started(options);
  auto client = connected(*simulator);
  EXPECT_EQ(client->answer("G93 G1 X10 Y-5 F60"), "ok");
  EXPECT_EQ(client->answer("G1 A30 F120"), "ok");
  EXPECT_EQ(client->answer("G4 P0"), "ok");
  std::ifstream in(path);
  std::string header, first, second, extra;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(header, "line,x_deg,y_deg,z_deg,a_deg,duration_s");
  // Instantly (time scale 0) each block ends before the next arrives: rest to rest, 60/F
  // plus v/a (v = 11.18 deg/s at a = 402.5 deg/s^2; 60 deg/s at 480).
  EXPECT_EQ(first, "1,10.000000,-5.000000,0.000000,0.000000,1.027778");
  EXPECT_EQ(second, "2,10.000000,-5.000000,0.000000,30.000000,0.625000");
  EXPECT_FALSE(std::getline(in, extra));
  simulator->stop();
  std::filesystem::remove(path);
}

TEST(ArmsimLifecycle, PowersOnAtTheArmFilesHome) {
  SimulatorOptions options;
  options.time_scale = 0;
  Simulator simulator(options);
  simulator.start();
  const control::Arm arm = control::readArm(control::defaultArmPath());
  const auto position = simulator.position_deg();
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(position[j], arm.home_rad[j] * 180 / M_PI, 1e-9) << j;
  EXPECT_NE(position[2], 0);  // the shipped home folds the elbow: not the zero pose
}

TEST(ArmsimLifecycle, BindFailureThrowsAndBadOptionsAreRefused) {
  auto first = started(optionsWith(0));
  SimulatorOptions same_port = optionsWith(0);
  same_port.port = first->port();
  Simulator second(same_port);
  EXPECT_THROW(second.start(), std::runtime_error);
  SimulatorOptions bad = optionsWith(0);
  bad.flavor = "marlin";
  EXPECT_THROW(Simulator{bad}, std::invalid_argument);
  bad = optionsWith(-1);
  EXPECT_THROW(Simulator{bad}, std::invalid_argument);
  bad = optionsWith(0);
  bad.arm.joints.resize(3);
  EXPECT_THROW(Simulator{bad}, std::invalid_argument);
  first->stop();
  first->stop();  // twice is fine
}

}  // namespace
}  // namespace shufa::armsim
