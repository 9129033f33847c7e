// Runs dispatched jobs and machine operations on the one controller: one at a time, each on
// a connection of its own, with pause, resume, cancel and an emergency stop that works
// whatever the controller is doing (a job, a park, a jog, a setting).
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/kinematics.hpp"
#include "dispatch/dispatch.hpp"
#include "machine/machine.hpp"
#include "storage/states.hpp"

namespace shufa::server {

/// What a job looks like while it runs (and after: the last state it reached).
struct JobStatus {
  JobState state = JobState::kPlanned;
  double progress = 0;  ///< Acknowledged lines over all lines.
  std::vector<double> position_deg;
  std::string error;
  long last_acked_line = -1;
  long lines_total = 0;
  int last_acked_stroke = 0;  ///< 1-based stroke of the whole job the last ok reached; 0: none.
  double elapsed_s = 0;       ///< Since streaming began.
  double remaining_s = 0;     ///< Planned time after the last acknowledged line.
};

class JobRunner {
 public:
  /// `on_change(job_id, status)` is called by start() with "running" (before the streaming
  /// thread exists), then from the streaming thread on every state change and at most every
  /// second while running (the server stores it). The end (done, failed, cancelled) is
  /// reported before status() shows it, so that what a client saw is stored.
  using ChangeCallback = std::function<void(const std::string&, const JobStatus&)>;
  JobRunner(std::string controller_url, ChangeCallback on_change);
  ~JobRunner();  ///< Stops a running job.
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  /// Makes a job's lines on the job's own connection, from where the arm is then; throws
  /// (with the reason) to end the job failed with nothing sent.
  using Builder = std::function<std::vector<std::string>(machine::Machine&)>;
  /// Starts the job on its own thread; false (with `why`) when the controller is busy.
  bool start(const std::string& job_id, control::Arm arm, Builder builder, std::string* why);
  /// Runs `operation` on a connection of its own, on this thread, while nothing else uses
  /// the controller; false (with `why`) when something does. stopAll() during it halts the
  /// controller through that connection. Exceptions from `operation` propagate.
  bool exclusive(const control::Arm& arm, const std::function<void(machine::Machine&)>& operation,
                 std::string* why);

  /// The job's live status, when it is the current or last job run.
  std::optional<JobStatus> status(const std::string& job_id) const;
  /// The current or last job's id and status; nullopt before the first.
  std::optional<std::pair<std::string, JobStatus>> current() const;
  bool pause(const std::string& job_id);
  bool resume(const std::string& job_id);
  bool cancel(const std::string& job_id);
  /// Emergency stop: the running job or operation, if any, is stopped (feed hold, soft reset);
  /// with none, a feed hold and soft reset are sent straight to the controller. Returns the
  /// number of controllers told to stop.
  int stopAll();
  std::string controllerUrl() const;
  /// Points later jobs at another controller; false (with `why`) while a job runs.
  bool setControllerUrl(const std::string& url, std::string* why);
  /// Whether a job or an operation holds the controller now.
  bool busy() const;

 private:
  void run(std::string job_id, std::string controller_url, control::Arm arm, Builder builder);
  /// Waits (briefly) while an operation holds the controller: a status poll must not turn a
  /// click on Write away. True when nothing holds it now.
  bool waitUntilFree(std::unique_lock<std::mutex>& lock);
  void release();
  /// The job's state from a status report, a pause or resume not yet seen kept (mutex_ held).
  JobState followHold(dispatch::MachineState reported);
  void update(const std::function<void(JobStatus&)>& change, bool notify);
  dispatch::StreamResult streamJob(machine::Machine& machine, const Builder& builder);

  std::string controller_url_;
  ChangeCallback on_change_;
  mutable std::mutex mutex_;
  std::string job_id_;
  JobStatus status_;
  bool running_ = false;                    ///< A job or an operation holds the controller.
  bool job_holds_ = false;                  ///< ... and it is a job (not an operation).
  std::condition_variable released_;        ///< Signalled when running_ clears.
  std::string holder_;                      ///< What holds it, for messages.
  dispatch::Streamer* streamer_ = nullptr;  ///< The holder's connection, under mutex_.
  bool stop_requested_ = false;
  /// A pause or resume asked for and not yet seen in a status report.
  enum class Asked { kNone, kHold, kResume } asked_ = Asked::kNone;
  std::thread thread_;
};

/// Ids of the runner's own jobs (a park), which no stored job has: `park-N`.
inline bool isMachineJobId(const std::string& id) { return id.rfind("park-", 0) == 0; }

/// How far a run got, as the API shows it and the store keeps it: elapsed_s, remaining_s,
/// last_acked_stroke, lines_total.
nlohmann::json runJson(const JobStatus& status);

/// 1-based job stroke of each line: the last `; character C stroke S, job stroke K` comment
/// at or before it (0 before the first).
std::vector<int> strokeOfLines(const std::vector<std::string>& lines);

}  // namespace shufa::server
