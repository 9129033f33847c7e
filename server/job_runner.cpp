#include "job_runner.hpp"

#include <chrono>

namespace shufa::server {

JobRunner::JobRunner(std::string controller_url, ChangeCallback on_change)
    : controller_url_(std::move(controller_url)), on_change_(std::move(on_change)) {}

JobRunner::~JobRunner() {
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
    if (streamer_) streamer_->stop();
  }
  if (thread_.joinable()) thread_.join();
}

bool JobRunner::start(const std::string& job_id, std::vector<std::string> lines,
                      FirstMoveCheck first_move, std::string* why) {
  JobStatus running;
  {
    std::lock_guard lock(mutex_);
    if (running_) {
      if (why) *why = "the controller is busy with job " + job_id_;
      return false;
    }
    if (thread_.joinable()) thread_.join();  // the last job's thread has finished
    running_ = true;  // from here on the controller is this job's: other starts are refused
    stop_requested_ = false;
    job_id_ = job_id;
    status_ = JobStatus{};
    status_.state = "running";
    running = status_;
  }
  // "running" is reported before the thread exists, so that it can never land after the
  // job's end (a controller that refuses the connection ends a job within microseconds).
  if (on_change_) on_change_(job_id, running);
  std::lock_guard lock(mutex_);
  thread_ = std::thread(&JobRunner::run, this, job_id, controller_url_, std::move(lines),
                        std::move(first_move));
  return true;
}

bool JobRunner::setControllerUrl(const std::string& url, std::string* why) {
  std::lock_guard lock(mutex_);
  if (running_) {
    if (why) *why = "the controller is busy with job " + job_id_;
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

void JobRunner::run(std::string job_id, std::string controller_url, std::vector<std::string> lines,
                    FirstMoveCheck first_move) {
  dispatch::StreamResult result;
  // Owned here so that the pointer others stop through is cleared before it is destroyed.
  std::unique_ptr<dispatch::Streamer> streamer;
  try {
    streamer = std::make_unique<dispatch::Streamer>(dispatch::openTransport(controller_url));
    streamer->connect();
    {
      std::lock_guard lock(mutex_);
      streamer_ = streamer.get();
    }
    auto last_notice = std::chrono::steady_clock::now();
    const auto on_progress = [&](const dispatch::Progress& progress) {
      {
        // A stop that came between the check below and the start of streaming.
        std::lock_guard lock(mutex_);
        if (stop_requested_) streamer->stop();
      }
      const bool notify = std::chrono::steady_clock::now() - last_notice > std::chrono::seconds(1);
      if (notify) last_notice = std::chrono::steady_clock::now();
      update(
          [&](JobStatus& s) {
            s.progress =
                progress.lines_total ? double(progress.lines_acked) / progress.lines_total : 0;
            s.position_deg = progress.position;
            s.last_acked_line = progress.lines_acked - 1;
            if (s.state == "running" || s.state == "paused") {
              s.state = progress.state == dispatch::MachineState::Hold ? "paused" : "running";
            }
          },
          notify);
    };
    bool stopped_early = false;
    {
      std::lock_guard lock(mutex_);
      stopped_early = stop_requested_;
    }
    const std::string first_move_problem =
        first_move ? first_move(streamer->info().status.machine_pos) : std::string();
    if (stopped_early) {
      result.outcome = dispatch::Outcome::Cancelled;
      result.error = "cancelled before the first line was sent";
    } else if (!first_move_problem.empty()) {
      result.outcome = dispatch::Outcome::Failed;
      result.error = "nothing sent: " + first_move_problem;
    } else {
      result = streamer->stream(lines, on_progress);
    }
  } catch (const std::exception& error) {
    result.outcome = dispatch::Outcome::Failed;
    result.error = error.what();
  }
  {
    std::lock_guard lock(mutex_);
    streamer_ = nullptr;
  }
  streamer.reset();
  JobStatus end;
  {
    std::lock_guard lock(mutex_);
    end = status_;
  }
  end.state = result.outcome == dispatch::Outcome::Done        ? "done"
              : result.outcome == dispatch::Outcome::Cancelled ? "cancelled"
                                                               : "failed";
  if (result.outcome == dispatch::Outcome::Done) end.progress = 1;
  end.error = result.error;
  end.last_acked_line = result.last_acked_line;
  if (!result.position.empty()) end.position_deg = result.position;
  // Stored before it is shown: a client that has seen the end finds it after a restart.
  if (on_change_) on_change_(job_id, end);
  std::lock_guard lock(mutex_);
  status_ = end;
  running_ = false;
}

std::optional<JobStatus> JobRunner::status(const std::string& job_id) const {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_) return std::nullopt;
  return status_;
}

bool JobRunner::pause(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_ || !streamer_ || status_.state != "running") return false;
  if (!streamer_->hold()) return false;
  status_.state = "paused";
  return true;
}

bool JobRunner::resume(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_ || !streamer_ || status_.state != "paused") return false;
  if (!streamer_->resume()) return false;
  status_.state = "running";
  return true;
}

bool JobRunner::cancel(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  if (job_id != job_id_ || !running_) return false;
  stop_requested_ = true;
  if (streamer_) streamer_->stop();
  return true;
}

int JobRunner::stopAll() {
  {
    std::lock_guard lock(mutex_);
    if (running_) {
      stop_requested_ = true;
      if (streamer_) streamer_->stop();
      return 1;
    }
  }
  // Nothing of ours streams; the arm may still move (another sender, a dropped job): halt it.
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
