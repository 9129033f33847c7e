#include "job_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace shufa::server {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point then) {
  return std::chrono::duration<double>(Clock::now() - then).count();
}

}  // namespace

nlohmann::json runJson(const JobStatus& status) {
  const auto rounded = [](double seconds) { return std::round(seconds * 10) / 10; };
  return {{"elapsed_s", rounded(status.elapsed_s)},
          {"remaining_s", rounded(std::max(0.0, status.remaining_s))},
          {"last_acked_stroke", status.last_acked_stroke},
          {"lines_total", status.lines_total}};
}

std::vector<int> strokeOfLines(const std::vector<std::string>& lines) {
  std::vector<int> strokes;
  strokes.reserve(lines.size());
  int stroke = 0;
  for (const std::string& line : lines) {
    int c = 0, s = 0, k = 0;
    if (line.rfind("; character", 0) == 0 &&
        std::sscanf(line.c_str(), "; character %d stroke %d, job stroke %d", &c, &s, &k) == 3)
      stroke = k;
    strokes.push_back(stroke);
  }
  return strokes;
}

JobRunner::JobRunner(std::string controller_url, ChangeCallback on_change)
    : controller_url_(std::move(controller_url)), on_change_(std::move(on_change)) {}

JobRunner::~JobRunner() {
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
    if (streamer_) job_holds_ ? streamer_->stop() : static_cast<void>(streamer_->halt());
  }
  if (thread_.joinable()) thread_.join();
}

bool JobRunner::waitUntilFree(std::unique_lock<std::mutex>& lock) {
  // Operations take milliseconds (a homing cycle longer); jobs are not waited for.
  released_.wait_for(lock, std::chrono::seconds(3), [this] { return !running_ || job_holds_; });
  return !running_;
}

void JobRunner::release() {
  {
    std::lock_guard lock(mutex_);
    streamer_ = nullptr;
    running_ = job_holds_ = false;
  }
  released_.notify_all();
}

bool JobRunner::start(const std::string& job_id, control::Arm arm, Builder builder,
                      std::string* why) {
  JobStatus running;
  {
    std::unique_lock lock(mutex_);
    if (!waitUntilFree(lock)) {
      if (why) *why = "the controller is busy with " + holder_;
      return false;
    }
    if (thread_.joinable()) thread_.join();  // the last job's thread has finished
    running_ = job_holds_ = true;            // from here on the controller is this job's
    holder_ = "job " + job_id;
    stop_requested_ = false;
    job_id_ = job_id;
    asked_ = Asked::kNone;
    status_ = JobStatus{};
    status_.state = JobState::kRunning;
    running = status_;
  }
  // "running" is reported before the thread exists, so that it can never land after the
  // job's end (a controller that refuses the connection ends a job within microseconds).
  if (on_change_) on_change_(job_id, running);
  std::lock_guard lock(mutex_);
  thread_ = std::thread(&JobRunner::run, this, job_id, controller_url_, std::move(arm),
                        std::move(builder));
  return true;
}

bool JobRunner::exclusive(const control::Arm& arm,
                          const std::function<void(machine::Machine&)>& operation,
                          std::string* why) {
  std::string url;
  {
    std::unique_lock lock(mutex_);
    if (!waitUntilFree(lock)) {
      if (why) *why = "the controller is busy with " + holder_;
      return false;
    }
    running_ = true;
    holder_ = "a machine command";
    stop_requested_ = false;
    url = controller_url_;
  }
  // The pointer others stop through is cleared, then the connection closed, then the
  // controller released: the next command must not find this connection still open (a
  // controller that serves one client at a time turns it away).
  std::unique_ptr<machine::Machine> machine;
  struct Release {
    JobRunner& runner;
    std::unique_ptr<machine::Machine>& machine;
    ~Release() {
      {
        std::lock_guard lock(runner.mutex_);
        runner.streamer_ = nullptr;
      }
      machine.reset();
      runner.release();
    }
  } release{*this, machine};
  machine = std::make_unique<machine::Machine>(dispatch::openTransport(url, 3), arm);
  machine->connect();
  {
    std::lock_guard lock(mutex_);
    if (stop_requested_) throw machine::MachineRefused("stopped before it started");
    streamer_ = &machine->streamer();
  }
  operation(*machine);
  return true;
}

bool JobRunner::setControllerUrl(const std::string& url, std::string* why) {
  std::unique_lock lock(mutex_);
  if (!waitUntilFree(lock)) {
    if (why) *why = "the controller is busy with " + holder_;
    return false;
  }
  controller_url_ = url;
  return true;
}

std::string JobRunner::controllerUrl() const {
  std::lock_guard lock(mutex_);
  return controller_url_;
}

void JobRunner::update(const std::function<void(JobStatus&)>& change, bool notify) {
  std::string id;
  JobStatus copy;
  {
    std::lock_guard lock(mutex_);
    change(status_);
    id = job_id_;
    copy = status_;
  }
  if (notify && on_change_) on_change_(id, copy);
}

dispatch::StreamResult JobRunner::streamJob(machine::Machine& machine, const Builder& builder) {
  dispatch::StreamResult result;
  std::vector<std::string> lines;
  try {
    lines = builder(machine);
  } catch (const std::exception& error) {
    std::lock_guard lock(mutex_);
    // A STOP while the job was being made ready cuts its commands short: cancelled.
    result.outcome = stop_requested_ ? dispatch::Outcome::Cancelled : dispatch::Outcome::Failed;
    result.error = std::string("nothing sent: ") + error.what();
    return result;
  }
  const std::vector<double> line_times = dispatch::plannedLineTimes(lines);
  const std::vector<int> strokes = strokeOfLines(lines);
  const double total_s = line_times.empty() ? 0 : line_times.back();
  const auto start = Clock::now();
  auto last_notice = start;
  update(
      [&](JobStatus& s) {
        s.lines_total = static_cast<long>(lines.size());
        s.remaining_s = total_s;
      },
      false);
  const auto on_progress = [&](const dispatch::Progress& progress) {
    {
      // A stop that came between the check before streaming and its start.
      std::lock_guard lock(mutex_);
      if (stop_requested_) machine.stop();
    }
    const bool notify = Clock::now() - last_notice > std::chrono::seconds(1);
    if (notify) last_notice = Clock::now();
    const long acked = std::min<long>(progress.lines_acked, static_cast<long>(lines.size()));
    update(
        [&](JobStatus& s) {
          s.progress = progress.lines_total ? double(acked) / progress.lines_total : 0;
          s.position_deg = progress.position;
          s.last_acked_line = acked - 1;
          s.last_acked_stroke = acked > 0 ? strokes[acked - 1] : 0;
          s.elapsed_s = secondsSince(start);
          s.remaining_s = total_s - (acked > 0 ? line_times[acked - 1] : 0);
          if (s.state == JobState::kRunning || s.state == JobState::kPaused)
            s.state = followHold(progress.state);
        },
        notify);
  };
  return machine.stream(lines, on_progress);
}

void JobRunner::run(std::string job_id, std::string controller_url, control::Arm arm,
                    Builder builder) {
  dispatch::StreamResult result;
  // Owned here so that the pointer others stop through is cleared before it is destroyed.
  std::unique_ptr<machine::Machine> machine;
  try {
    machine =
        std::make_unique<machine::Machine>(dispatch::openTransport(controller_url), std::move(arm));
    machine->connect();
    bool stopped_early = false;
    {
      std::lock_guard lock(mutex_);
      streamer_ = &machine->streamer();
      stopped_early = stop_requested_;
    }
    if (stopped_early) {
      result.outcome = dispatch::Outcome::Cancelled;
      result.error = "cancelled before the first line was sent";
    } else {
      result = streamJob(*machine, builder);
    }
  } catch (const std::exception& error) {
    result.outcome = dispatch::Outcome::Failed;
    result.error = error.what();
  }
  {
    std::lock_guard lock(mutex_);
    streamer_ = nullptr;
  }
  machine.reset();
  JobStatus end;
  {
    std::lock_guard lock(mutex_);
    end = status_;
  }
  end.state = result.outcome == dispatch::Outcome::Done        ? JobState::kDone
              : result.outcome == dispatch::Outcome::Cancelled ? JobState::kCancelled
                                                               : JobState::kFailed;
  if (result.outcome == dispatch::Outcome::Done) {
    end.progress = 1;
    end.remaining_s = 0;
  }
  end.error = result.error;
  end.last_acked_line = result.last_acked_line;
  if (!result.position.empty()) end.position_deg = result.position;
  // Stored before it is shown: a client that has seen the end finds it after a restart.
  if (on_change_) on_change_(job_id, end);
  {
    std::lock_guard lock(mutex_);
    status_ = end;
  }
  release();
}

std::optional<JobStatus> JobRunner::status(const std::string& job_id) const {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_) return std::nullopt;
  return status_;
}

std::optional<std::pair<std::string, JobStatus>> JobRunner::current() const {
  std::lock_guard lock(mutex_);
  if (job_id_.empty()) return std::nullopt;
  return std::pair{job_id_, status_};
}

JobState JobRunner::followHold(dispatch::MachineState reported) {
  const bool held = reported == dispatch::MachineState::Hold;
  if ((asked_ == Asked::kHold && held) || (asked_ == Asked::kResume && !held))
    asked_ = Asked::kNone;
  // GRBL ignores `~` until a hold has come to rest (Hold:1): asked again until it runs.
  if (asked_ == Asked::kResume && streamer_) streamer_->resume();
  const bool paused = asked_ == Asked::kHold || (asked_ == Asked::kNone && held);
  return paused ? JobState::kPaused : JobState::kRunning;
}

bool JobRunner::pause(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_ || !streamer_ || status_.state != JobState::kRunning) return false;
  if (!streamer_->hold()) return false;
  // Paused from now on, though the next report may still say Run: resume must work at once.
  asked_ = Asked::kHold;
  status_.state = JobState::kPaused;
  return true;
}

bool JobRunner::resume(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_ || !streamer_ || status_.state != JobState::kPaused) return false;
  if (!streamer_->resume()) return false;
  asked_ = Asked::kResume;
  status_.state = JobState::kRunning;
  return true;
}

bool JobRunner::cancel(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_ || !running_ || isFinal(status_.state)) return false;
  stop_requested_ = true;
  if (streamer_) streamer_->stop();
  return true;
}

int JobRunner::stopAll() {
  {
    std::lock_guard lock(mutex_);
    if (running_) {
      stop_requested_ = true;
      // A job's stop cancels it before its first line too (a reset then would read as the
      // controller rebooting mid-job); a machine command's halts the arm at once (a jog).
      if (streamer_) job_holds_ ? streamer_->stop() : static_cast<void>(streamer_->halt());
      return 1;
    }
  }
  // Nothing of ours holds it; the arm may still move (another sender, a jog left running).
  try {
    auto transport = dispatch::openTransport(controllerUrl(), 2);
    transport->write(std::string(1, dispatch::kFeedHold), 1);
    transport->write(std::string(1, dispatch::kSoftReset), 1);
    return 1;
  } catch (const std::exception&) {
    return 0;
  }
}

bool JobRunner::busy() const {
  std::lock_guard lock(mutex_);
  return running_;
}

}  // namespace shufa::server
