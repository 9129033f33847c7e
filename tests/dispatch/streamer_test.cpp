// The streamer against the real simulator (tools/armsim) over real TCP: flow control into a
// 128-byte buffer, the buffer size from $I, every failure a job can meet, hold, resume, stop.
// Times are kept short (time_scale 0 where timing does not matter); no tight timing asserts.
#include "dispatch/dispatch.hpp"

#include "armsim/simulator.hpp"
#include "control/kinematics.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <pty.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <thread>

namespace shufa::dispatch {
namespace {

using namespace std::chrono_literals;

const control::Arm& shippedArm() {
  static const control::Arm arm = control::readArm(control::defaultArmPath());
  return arm;
}

armsim::SimulatorOptions simOptions(const std::string& flavor, int rx_buffer_bytes,
                                    double time_scale, int planner_blocks = 100) {
  armsim::SimulatorOptions options;
  options.arm = shippedArm();
  options.flavor = flavor;
  options.rx_buffer_bytes = rx_buffer_bytes;
  options.time_scale = time_scale;
  options.planner_blocks = planner_blocks;
  options.power_on = "home";
  options.settings = "arm";
  return options;
}

std::string urlOf(const armsim::Simulator& sim) {
  return "tcp://127.0.0.1:" + std::to_string(sim.port());
}

armsim::Joints jointsAt(int move) {
  const double t = move * 0.013;
  return {60 * std::sin(t), 40 * std::sin(1.3 * t), -30 * std::cos(0.7 * t), 20 * std::sin(2 * t)};
}

std::string moveLine(const armsim::Joints& joints_deg, double block_s, int axes = 4) {
  char line[128];
  if (axes == 3)
    std::snprintf(line, sizeof line, "G1 X%.3f Y%.3f Z%.3f F%.1f", joints_deg[0], joints_deg[1],
                  joints_deg[2], 60 / block_s);
  else
    std::snprintf(line, sizeof line, "G1 X%.3f Y%.3f Z%.3f A%.3f F%.1f", joints_deg[0],
                  joints_deg[1], joints_deg[2], joints_deg[3], 60 / block_s);
  return line;
}

// A G93 joint program: the header line, then `moves` blocks of block_s seconds each.
std::vector<std::string> jointJob(int moves, double block_s, int axes = 4) {
  std::vector<std::string> lines = {"G21 G90 G93"};
  for (int move = 0; move < moves; ++move) lines.push_back(moveLine(jointsAt(move), block_s, axes));
  return lines;
}

// Bytes in flight were the lines from..to (inclusive) at once: each with its newline.
int bytesOf(const std::vector<std::string>& lines, long from, long to) {
  int bytes = 0;
  for (long i = from; i <= to; ++i) bytes += static_cast<int>(lines[i].size()) + 1;
  return bytes;
}

bool sameJoints(const armsim::Joints& a, const armsim::Joints& b, int axes = 4) {
  for (int i = 0; i < axes; ++i)
    if (std::abs(a[i] - b[i]) > 1e-3) return false;
  return true;
}

// The simulator serves one client: until it has seen the last one go, it refuses the next.
void connectWhenFree(Streamer& streamer) {
  for (int attempt = 0;; ++attempt) {
    try {
      streamer.connect();
      return;
    } catch (const DispatchError& error) {
      if (attempt == 50 || std::string(error.what()).find("busy") == std::string::npos) throw;
      std::this_thread::sleep_for(20ms);
    }
  }
}

// A simulator started for one test, with a streamer connected to it.
struct Bench {
  explicit Bench(armsim::SimulatorOptions options, StreamerParams params = {})
      : sim(std::move(options)) {
    sim.start();
    streamer = std::make_unique<Streamer>(makeTransport(urlOf(sim)), params);
    info = streamer->connect();
  }
  armsim::Simulator sim;
  std::unique_ptr<Streamer> streamer;
  ControllerInfo info;
};

// Runs stream() on its own thread, as a UI would, keeping the progress where a test can wait
// for it; `result` is the job's end (its destructor waits for it).
struct Background {
  Background(Streamer& streamer, const std::vector<std::string>& job) {
    result = std::async(std::launch::async, [&streamer, &job, this] {
      return streamer.stream(job,
                             [this](const Progress& progress) { acked = progress.lines_acked; });
    });
  }
  bool waitForAcked(long lines, std::chrono::milliseconds limit = 10s) {
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (acked < lines && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(10ms);
    return acked >= lines;
  }
  std::atomic<long> acked = 0;
  std::future<StreamResult> result;
};

TEST(DispatchStream, LongJobNeverOverfillsA128ByteBuffer) {
  Bench bench(simOptions("grblhal", 128, 0));
  EXPECT_EQ(bench.info.rx_buffer_bytes, 128);
  EXPECT_EQ(bench.info.rx_bound_bytes, 127);
  const auto job = jointJob(3000, 0.05);
  long reports = 0;
  const StreamResult result = bench.streamer->stream(job, [&](const Progress& progress) {
    ++reports;
    EXPECT_EQ(progress.lines_total, static_cast<long>(job.size()));
  });
  ASSERT_EQ(result.outcome, Outcome::Done) << result.error;
  EXPECT_EQ(result.lines_sent, static_cast<long>(job.size()));
  EXPECT_EQ(result.last_acked_line, static_cast<long>(job.size()) - 1);
  EXPECT_LE(result.max_unacked_bytes, 127);
  EXPECT_GT(result.max_unacked_bytes, 100);  // the buffer was used, not one line at a time
  EXPECT_GE(reports, 1);
  const auto log = bench.sim.log();
  ASSERT_EQ(log.size(), 3000u);
  for (std::size_t i = 0; i < log.size(); ++i) {
    ASSERT_TRUE(sameJoints(log[i].joints_deg, jointsAt(static_cast<int>(i)))) << "move " << i;
    if (i > 0) {
      ASSERT_GT(log[i].line, log[i - 1].line);
    }
  }
  ASSERT_EQ(result.position.size(), 4u);
  EXPECT_NEAR(result.position[0], jointsAt(2999)[0], 1e-3);
  EXPECT_EQ(result.state, MachineState::Idle);
}

TEST(DispatchStream, ReadsTheBufferSizeFromBuildInfo) {
  Bench grbl(simOptions("grbl", 128, 0));
  EXPECT_EQ(grbl.info.build.rx_buffer_bytes, 128);
  EXPECT_EQ(grbl.info.rx_bound_bytes, 127);
  const StreamResult three_axes = grbl.streamer->stream(jointJob(300, 0.05, 3));
  ASSERT_EQ(three_axes.outcome, Outcome::Done) << three_axes.error;
  EXPECT_LE(three_axes.max_unacked_bytes, 127);

  Bench hal(simOptions("grblhal", 1024, 0));
  EXPECT_EQ(hal.info.build.rx_buffer_bytes, 1024);
  EXPECT_EQ(hal.info.build.axis_letters, "XYZA");
  EXPECT_EQ(hal.info.rx_bound_bytes, 1023);
  const StreamResult four_axes = hal.streamer->stream(jointJob(300, 0.05));
  ASSERT_EQ(four_axes.outcome, Outcome::Done) << four_axes.error;
  EXPECT_LE(four_axes.max_unacked_bytes, 1023);
  EXPECT_GT(four_axes.max_unacked_bytes, 127);

  StreamerParams small;
  small.rx_buffer_bytes = 64;  // the caller knows better than $I
  Bench overridden(simOptions("grblhal", 1024, 0), small);
  EXPECT_EQ(overridden.info.rx_bound_bytes, 63);
  const StreamResult result = overridden.streamer->stream(jointJob(100, 0.05));
  ASSERT_EQ(result.outcome, Outcome::Done) << result.error;
  EXPECT_LE(result.max_unacked_bytes, 63);
}

TEST(DispatchStream, RefusesAnImpossibleJobBeforeSendingIt) {
  Bench bench(simOptions("grblhal", 1024, 0));
  auto refused = [&](std::vector<std::string> job) {
    try {
      bench.streamer->stream(job);
    } catch (const DispatchError& error) {
      return std::string(error.what());
    }
    return std::string();
  };
  EXPECT_NE(refused({"G21 G90 G93", "G1 X1 F60 (ready!)"}).find("line 1"), std::string::npos);
  EXPECT_NE(refused({"G1 X1 B2 F60"}).find("moves axis B"), std::string::npos);
  EXPECT_NE(refused({"G1 X1 F60 (" + std::string(2000, 'x') + ")"}).find("longer"),
            std::string::npos);
  EXPECT_TRUE(bench.sim.log().empty());

  Bench grbl(simOptions("grbl", 128, 0));  // its $I names no axes: the controller decides
  const StreamResult result = grbl.streamer->stream(jointJob(5, 0.05));
  EXPECT_EQ(result.outcome, Outcome::Failed);
  EXPECT_EQ(result.error_code, 20);
  EXPECT_EQ(result.error_line, 1);
  EXPECT_EQ(result.last_acked_line, 0);
}

TEST(DispatchStream, AnErrorStopsTheJobAtThatLine) {
  Bench bench(simOptions("grblhal", 128, 0));
  const auto job = jointJob(1000, 0.05);
  const long bad_line = 500;
  // The simulator numbers lines from 1 since it started, `$I` (connect) first.
  bench.sim.injectError(bad_line + 2, 33);
  const StreamResult result = bench.streamer->stream(job);
  ASSERT_EQ(result.outcome, Outcome::Failed);
  EXPECT_EQ(result.error_code, 33);
  EXPECT_EQ(result.error_line, bad_line);
  EXPECT_EQ(result.last_acked_line, bad_line - 1);
  EXPECT_NE(result.error.find("error:33"), std::string::npos) << result.error;
  EXPECT_NE(result.error.find("line 500"), std::string::npos) << result.error;
  // Nothing was sent beyond what was in flight when the error came.
  EXPECT_LE(bytesOf(job, bad_line, result.lines_sent - 1), 127);
  const auto log = bench.sim.log();
  ASSERT_GE(log.size(), static_cast<std::size_t>(bad_line - 1));
  for (long move = 0; move < bad_line - 1; ++move)
    ASSERT_TRUE(sameJoints(log[move].joints_deg, jointsAt(move))) << move;
  for (const auto& logged : log)  // the rejected line never moved
    EXPECT_FALSE(sameJoints(logged.joints_deg, jointsAt(bad_line - 1)));
  EXPECT_LE(static_cast<long>(log.size()), result.lines_sent - 2);
}

TEST(DispatchStream, ASoftLimitAlarmStopsTheJob) {
  Bench bench(simOptions("grblhal", 1024, 0));
  auto job = jointJob(50, 0.05);
  job[30] = "G1 X150.000 Y0.000 Z0.000 A0.000 F600.0";  // X's limit is 120
  const StreamResult result = bench.streamer->stream(job);
  ASSERT_EQ(result.outcome, Outcome::Failed);
  EXPECT_EQ(result.alarm_code, 2);
  EXPECT_NE(result.error.find("ALARM:2"), std::string::npos) << result.error;
  EXPECT_EQ(result.last_acked_line, 29);  // the line beyond the limit got no ok
  for (const auto& logged : bench.sim.log()) EXPECT_LE(logged.joints_deg[0], 120);

  // The next job is refused while the controller is in Alarm ...
  try {
    bench.streamer->stream(jointJob(3, 0.05));
    ADD_FAILURE() << "streamed into an Alarm";
  } catch (const DispatchError& error) {
    EXPECT_NE(std::string(error.what()).find("Alarm"), std::string::npos) << error.what();
  }
  // ... unless the caller opts in to unlocking it.
  StreamerParams unlock;
  unlock.unlock_alarm = true;
  Streamer unlocking(makeTransport(urlOf(bench.sim)), unlock);
  bench.streamer.reset();
  connectWhenFree(unlocking);
  const StreamResult again = unlocking.stream(jointJob(3, 0.05));
  EXPECT_EQ(again.outcome, Outcome::Done) << again.error;
}

TEST(DispatchStream, HoldThenResumeCompletes) {
  StreamerParams params;
  params.timeout_s = 0.5;  // held for longer than this: the status reports keep the job alive
  Bench bench(simOptions("grblhal", 1024, 1), params);
  const auto job = jointJob(30, 0.05);
  Background run(*bench.streamer, job);
  ASSERT_TRUE(run.waitForAcked(2));
  EXPECT_TRUE(bench.streamer->hold());
  std::this_thread::sleep_for(800ms);
  EXPECT_EQ(bench.streamer->lastStatus().state, MachineState::Hold);
  const std::size_t moved_while_held = bench.sim.log().size();
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(bench.sim.log().size(), moved_while_held);
  EXPECT_TRUE(bench.streamer->resume());
  const StreamResult result = run.result.get();
  ASSERT_EQ(result.outcome, Outcome::Done) << result.error;
  EXPECT_EQ(bench.sim.log().size(), 30u);
}

TEST(DispatchStream, StopEndsTheJobCancelledWhileWaitingForRoom) {
  // A small buffer and planner keep the streamer waiting for room when stop() comes.
  Bench bench(simOptions("grblhal", 128, 1, 4));
  const auto job = jointJob(400, 0.05);
  Background run(*bench.streamer, job);
  ASSERT_TRUE(run.waitForAcked(5));
  const auto stopped_at = std::chrono::steady_clock::now();
  bench.streamer->stop();
  const StreamResult result = run.result.get();
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - stopped_at).count();
  EXPECT_EQ(result.outcome, Outcome::Cancelled) << result.error;
  EXPECT_LT(took_s, 4.0);
  EXPECT_LT(result.lines_sent, static_cast<long>(job.size()));
  EXPECT_LT(bench.sim.log().size(), job.size() - 1);
  const std::size_t moved = bench.sim.log().size();
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(bench.sim.log().size(), moved);  // nothing queued moves after the stop
  // The reset came after the hold had stopped the arm: no ALARM:3, the next job may start.
  EXPECT_EQ(result.state, MachineState::Idle) << result.error;
  EXPECT_EQ(bench.streamer->stream(jointJob(3, 0.05)).outcome, Outcome::Done);
}

TEST(DispatchStream, AThrowingProgressCallbackStopsTheArm) {
  Bench bench(simOptions("grblhal", 128, 1, 4));
  const StreamResult result = bench.streamer->stream(
      jointJob(400, 0.05), [](const Progress&) { throw std::runtime_error("display gone"); });
  EXPECT_EQ(result.outcome, Outcome::Failed);
  EXPECT_NE(result.error.find("display gone"), std::string::npos) << result.error;
  EXPECT_LT(bench.sim.log().size(), 50u);
}

// A serial cable to the simulator: a pseudo-terminal whose other side is relayed to the
// simulator's TCP port, as a USB-serial adapter is to a board. unplug() closes that side:
// reads of the device then fail with EIO, as when the cable is pulled.
class SerialCable {
 public:
  explicit SerialCable(int port) {
    char name[256] = {};
    if (::openpty(&master_, &slave_, name, nullptr, nullptr) != 0) return;
    device_ = name;
    socket_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(socket_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) return;
    relay_ = std::thread([this] { relay(); });
  }
  ~SerialCable() { unplug(); }
  bool ok() const { return relay_.joinable(); }
  std::string url() const { return "serial://" + device_ + "?baud=115200"; }
  void unplug() {
    stop_ = true;
    if (relay_.joinable()) relay_.join();
    for (int* fd : {&master_, &socket_, &slave_}) {
      if (*fd >= 0) ::close(*fd);
      *fd = -1;
    }
  }

 private:
  static bool copy(int from, int to) {
    char buffer[4096];
    const ssize_t got = ::read(from, buffer, sizeof buffer);
    if (got <= 0) return false;
    for (ssize_t sent = 0; sent < got;) {
      const ssize_t n = ::write(to, buffer + sent, static_cast<size_t>(got - sent));
      if (n <= 0) return false;
      sent += n;
    }
    return true;
  }
  void relay() {
    pollfd fds[2] = {{master_, POLLIN, 0}, {socket_, POLLIN, 0}};
    while (!stop_) {
      if (::poll(fds, 2, 20) <= 0) continue;
      if ((fds[0].revents & POLLIN) && !copy(master_, socket_)) return;
      if ((fds[1].revents & POLLIN) && !copy(socket_, master_)) return;
    }
  }

  int master_ = -1, slave_ = -1, socket_ = -1;
  std::string device_;
  std::atomic<bool> stop_ = false;
  std::thread relay_;
};

TEST(DispatchSerial, AJobStreamsOverASerialLineAndAnUnpluggedCableFailsIt) {
  armsim::Simulator sim(simOptions("grblhal", 128, 0.2, 4));
  sim.start();
  {
    SerialCable cable(sim.port());
    ASSERT_TRUE(cable.ok());
    Streamer streamer(makeTransport(cable.url()));
    const ControllerInfo info = streamer.connect();
    EXPECT_EQ(info.rx_buffer_bytes, 128);
    const auto whole = jointJob(60, 0.01);
    const StreamResult done = streamer.stream(whole);
    EXPECT_EQ(done.outcome, Outcome::Done) << done.error;
    EXPECT_EQ(done.last_acked_line, static_cast<long>(whole.size()) - 1);
    EXPECT_EQ(done.lines_sent, static_cast<long>(whole.size()));
  }
  // The simulator serves one client: the next cable waits until it has seen the last go.
  std::this_thread::sleep_for(300ms);
  SerialCable cable(sim.port());
  ASSERT_TRUE(cable.ok());
  Streamer streamer(makeTransport(cable.url()));
  connectWhenFree(streamer);
  const auto job = jointJob(400, 0.05);
  Background run(streamer, job);
  ASSERT_TRUE(run.waitForAcked(5));
  cable.unplug();
  const StreamResult result = run.result.get();
  EXPECT_EQ(result.outcome, Outcome::Failed);
  EXPECT_NE(result.error.find("device gone"), std::string::npos) << result.error;
  EXPECT_GE(result.last_acked_line, 4);
  EXPECT_LT(result.last_acked_line, static_cast<long>(job.size()) - 1);
  EXPECT_LT(result.lines_sent, static_cast<long>(job.size()));
  EXPECT_LE(bytesOf(job, result.last_acked_line + 1, result.lines_sent - 1), 127);
  EXPECT_THROW(streamer.stream(job), DispatchError);  // not connected any more
}

TEST(DispatchStream, ADroppedConnectionFailsCleanly) {
  Bench bench(simOptions("grblhal", 128, 1, 4));
  const auto job = jointJob(400, 0.05);
  Background run(*bench.streamer, job);
  ASSERT_TRUE(run.waitForAcked(5));
  bench.sim.dropClient();
  const StreamResult result = run.result.get();
  EXPECT_EQ(result.outcome, Outcome::Failed);
  EXPECT_NE(result.error.find("connection"), std::string::npos) << result.error;
  EXPECT_GE(result.last_acked_line, 4);
  EXPECT_LT(result.last_acked_line, static_cast<long>(job.size()) - 1);
  EXPECT_LT(result.lines_sent, static_cast<long>(job.size()));
  EXPECT_LE(bytesOf(job, result.last_acked_line + 1, result.lines_sent - 1), 127);
  EXPECT_THROW(bench.streamer->stream(job), DispatchError);  // not connected any more
  // The controller goes on with what its planner holds; a new connection sees that.
  bench.streamer->connect();
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(bench.streamer->stream(jointJob(3, 0.05)).outcome, Outcome::Done);
}

TEST(DispatchStream, ASilentControllerTimesOut) {
  StreamerParams params;
  params.timeout_s = 0.5;
  Bench bench(simOptions("grblhal", 128, 1, 4), params);
  const auto job = jointJob(400, 0.05);
  Background run(*bench.streamer, job);
  ASSERT_TRUE(run.waitForAcked(5));
  bench.sim.setStalled(true);
  const StreamResult result = run.result.get();
  bench.sim.setStalled(false);
  EXPECT_EQ(result.outcome, Outcome::Failed);
  EXPECT_NE(result.error.find("no byte"), std::string::npos) << result.error;
  EXPECT_LT(result.lines_sent, static_cast<long>(job.size()));
}

TEST(DispatchStream, ASlowControllerDoesNotTimeOut) {
  // One planner block of 1 s: every ok waits for the block before to end, longer than
  // timeout_s; the status reports keep the job alive.
  StreamerParams params;
  params.timeout_s = 0.6;
  Bench bench(simOptions("grblhal", 1024, 1, 1), params);
  const StreamResult result = bench.streamer->stream(jointJob(3, 1.0));
  ASSERT_EQ(result.outcome, Outcome::Done) << result.error;
  EXPECT_EQ(bench.sim.log().size(), 3u);
  EXPECT_GT(result.elapsed_s, 2.5);
}

TEST(DispatchStream, ResetOnConnectReadsTheBanner) {
  StreamerParams params;
  params.reset_on_connect = true;
  Bench bench(simOptions("grblhal", 1024, 0), params);
  EXPECT_EQ(bench.info.banner.rfind("GrblHAL ", 0), 0u) << bench.info.banner;
  EXPECT_EQ(bench.info.status.state, MachineState::Idle);
  EXPECT_EQ(bench.streamer->stream(jointJob(3, 0.05)).outcome, Outcome::Done);
}

TEST(DispatchStream, ABusyControllerIsExplained) {
  StreamerParams params;
  params.timeout_s = 0.5;
  Bench bench(simOptions("grblhal", 1024, 0), params);
  Streamer second(makeTransport(urlOf(bench.sim)), params);
  try {
    second.connect();
    ADD_FAILURE() << "a second client was served";
  } catch (const DispatchError& error) {
    EXPECT_NE(std::string(error.what()).find("busy"), std::string::npos) << error.what();
  }
}

TEST(DispatchStreamer, ControlsWithoutAConnectionDoNothing) {
  Streamer streamer(makeTransport("tcp://127.0.0.1:1"));
  EXPECT_FALSE(streamer.hold());
  EXPECT_FALSE(streamer.resume());
  streamer.stop();  // no job: no effect
  EXPECT_THROW(streamer.stream({"G1 X1 F60"}), DispatchError);
  StreamerParams bad;
  bad.timeout_s = 0;
  EXPECT_THROW(Streamer(makeTransport("tcp://127.0.0.1:1"), bad), DispatchError);
  EXPECT_THROW(Streamer(nullptr), DispatchError);
}

}  // namespace
}  // namespace shufa::dispatch
