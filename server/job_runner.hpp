// Runs dispatched jobs: one job at a time per controller, streamed on its own thread, with
// pause, resume, cancel and an emergency stop that works whatever the job is doing.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "dispatch/dispatch.hpp"

namespace shufa::server {

/// What a job looks like while it runs (and after: the last state it reached).
struct JobStatus {
  std::string state = "planned";  ///< planned, running, paused, done, failed, cancelled
  double progress = 0;            ///< Acknowledged lines over all lines.
  std::vector<double> position_deg;
  std::string error;
  long last_acked_line = -1;
};

class JobRunner {
 public:
  /// `on_change(job_id, status)` is called by start() with "running" (before the streaming
  /// thread exists), then from the streaming thread on every state change and at most every
  /// status interval while running (the server stores it). The end (done, failed,
  /// cancelled) is reported before status() shows it, so that what a client saw is stored.
  using ChangeCallback = std::function<void(const std::string&, const JobStatus&)>;
  JobRunner(std::string controller_url, ChangeCallback on_change);
  ~JobRunner();  ///< Stops a running job.
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  /// Given the arm's position (degrees, as the controller reports it on connect), what is
  /// wrong with the job's first move; empty when nothing is.
  using FirstMoveCheck = std::function<std::string(const std::vector<double>& position_deg)>;
  /// Starts streaming `lines` for job_id once `first_move` passes; false (with `why`) when
  /// another job holds the controller.
  bool start(const std::string& job_id, std::vector<std::string> lines, FirstMoveCheck first_move,
             std::string* why);
  /// The job's live status, when it is the current or last job run.
  std::optional<JobStatus> status(const std::string& job_id) const;
  bool pause(const std::string& job_id);
  bool resume(const std::string& job_id);
  bool cancel(const std::string& job_id);
  /// Emergency stop: the running job, if any, is stopped (feed hold, soft reset); with none
  /// running, a feed hold and soft reset are sent straight to the controller. Returns the
  /// number of controllers told to stop.
  int stopAll();
  std::string controllerUrl() const;
  /// Points later jobs at another controller; false (with `why`) while a job runs.
  bool setControllerUrl(const std::string& url, std::string* why);
  /// Whether a job is streaming now.
  bool busy() const;

 private:
  void run(std::string job_id, std::string controller_url, std::vector<std::string> lines,
           FirstMoveCheck first_move);
  void update(const std::function<void(JobStatus&)>& change, bool notify);

  std::string controller_url_;
  ChangeCallback on_change_;
  mutable std::mutex mutex_;
  std::string job_id_;
  JobStatus status_;
  bool running_ = false;
  dispatch::Streamer* streamer_ = nullptr;  ///< Set while streaming, under mutex_.
  bool stop_requested_ = false;
  std::thread thread_;
};

}  // namespace shufa::server
