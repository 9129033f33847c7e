// The streamer: waking a GRBL controller, then character-counting flow control (docs/dispatch.md).
// Only the streaming thread reads; every write and the close go through one mutex so that
// hold(), resume() and stop() can write realtime bytes from other threads between lines.
#include "dispatch/dispatch.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <sstream>
#include <utility>

namespace shufa::dispatch {
namespace {

using Clock = std::chrono::steady_clock;

// The longest the streaming loop waits before looking at stop() and the clock again.
constexpr double kLoopSliceS = 0.05;
// How long the banner after a soft reset may take to arrive.
constexpr double kResetBannerS = 2.0;
// Axis words a G-code line may hold; a job naming one the controller lacks is refused.
constexpr std::string_view kAxisLetters = "XYZABCUVW";

double secondsSince(Clock::time_point then) {
  return std::chrono::duration<double>(Clock::now() - then).count();
}

Clock::time_point after(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

double secondsUntil(Clock::time_point when) {
  return std::max(0.0, std::chrono::duration<double>(when - Clock::now()).count());
}

std::string trimmed(const std::string& line) {
  std::size_t end = line.size();
  while (end > 0 && (line[end - 1] == ' ' || line[end - 1] == '\t' || line[end - 1] == '\r')) --end;
  return line.substr(0, end);
}

std::string quoted(const std::vector<std::string>& lines, long index) {
  if (index < 0 || index >= static_cast<long>(lines.size())) return {};
  return " (`" + lines[static_cast<std::size_t>(index)] + "`)";
}

// A realtime character inside a line would act at once (GRBL picks them out of the stream
// anywhere, comments included), and a control byte would corrupt the line.
std::optional<char> forbiddenCharacter(const std::string& line) {
  for (const char c : line) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == kStatusQuery || c == kFeedHold || c == kCycleResume || byte >= 0x7f ||
        (byte < 0x20 && c != '\t'))
      return c;
  }
  return {};
}

// The axis letters a line moves, outside comments; none for `$` system commands.
std::string axesNamed(std::string_view line) {
  if (!line.empty() && line.front() == '$') {
    if (line.substr(0, 3) != "$J=") return {};
    line.remove_prefix(3);
  }
  std::string axes;
  bool in_comment = false;
  for (const char c : line) {
    if (c == ';') break;
    if (c == '(') in_comment = true;
    if (c == ')') in_comment = false;
    const char upper = (c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c;
    if (!in_comment && kAxisLetters.find(upper) != std::string_view::npos &&
        axes.find(upper) == std::string::npos)
      axes.push_back(upper);
  }
  return axes;
}

// The controller's axes: AXS's letters, else as many of XYZABC as OPT counts; "" unknown.
std::string controllerAxes(const BuildInfo& build) {
  if (!build.axis_letters.empty()) return build.axis_letters;
  if (build.axis_count && *build.axis_count > 0 && *build.axis_count <= 6)
    return std::string("XYZABC").substr(0, static_cast<std::size_t>(*build.axis_count));
  return {};
}

void validateParams(const StreamerParams& params) {
  if (!(params.timeout_s > 0)) throw DispatchError("StreamerParams.timeout_s must be > 0");
  if (!(params.status_interval_s > 0))
    throw DispatchError("StreamerParams.status_interval_s must be > 0");
  if (params.rx_buffer_bytes != 0 && params.rx_buffer_bytes < 2)
    throw DispatchError("StreamerParams.rx_buffer_bytes must be 0 (ask $I) or at least 2");
  if (!(params.halt_settle_s >= 0))
    throw DispatchError("StreamerParams.halt_settle_s must be >= 0");
}

// Whether the arm may still be moving. In a hold the reported feed decides when there is one
// (GRBL says Hold:1 while decelerating, Hold:0 once stopped; a feed of 0 is stopped either way).
bool isMoving(const StatusReport& status) {
  if (status.state == MachineState::Hold)
    return status.feed ? *status.feed > 0 : status.substate != 0;
  return status.state == MachineState::Run || status.state == MachineState::Jog ||
         status.state == MachineState::Home;
}

// `'!'`, `byte 0x18`: a character in messages.
std::string describeByte(char c) {
  const auto byte = static_cast<unsigned char>(c);
  if (byte > 0x20 && byte < 0x7f) return std::string("'") + c + "'";
  const char* hex = "0123456789abcdef";
  return std::string("byte 0x") + hex[byte >> 4] + hex[byte & 15];
}

// `0.5 s`, `5 s`: durations in messages.
std::string seconds(double value) {
  std::ostringstream text;
  text << value << " s";
  return text.str();
}

}  // namespace

std::string_view toString(Outcome outcome) {
  switch (outcome) {
    case Outcome::Done:
      return "done";
    case Outcome::Failed:
      return "failed";
    case Outcome::Cancelled:
      return "cancelled";
  }
  return "unknown";
}

struct Streamer::Impl {
  std::unique_ptr<Transport> transport;
  StreamerParams params;
  ControllerInfo info;
  bool woken = false;
  LineSplitter splitter;
  Clock::time_point last_byte = Clock::now();  ///< When any byte last arrived.
  mutable std::mutex mutex;                    ///< Writes, close, status.
  StatusReport status;
  std::vector<double> work_offset;
  std::string offset_source;  ///< Where work_offset was last read: "WCO" or "$#".
  std::atomic<bool> streaming{false};
  std::atomic<bool> stop_requested{false};
  bool stop_pending = false;  // stop() before stream(): the next stream() sends nothing.

  struct Job;
  ControllerInfo wake();
  void requireIdle();

  bool isOpen() {
    std::lock_guard lock(mutex);
    return transport->isOpen();
  }

  void write(std::string_view bytes) {
    std::lock_guard lock(mutex);
    transport->write(bytes, params.timeout_s);
  }

  // For other threads and for best-effort halts: never throws.
  bool tryWrite(std::string_view bytes) noexcept {
    try {
      std::lock_guard lock(mutex);
      if (!transport->isOpen()) return false;
      transport->write(bytes, params.timeout_s);
      return true;
    } catch (...) {
      return false;
    }
  }

  void close() {
    std::lock_guard lock(mutex);
    transport->close();
    woken = false;
  }

  // stop() holds the mutex while it checks `streaming` and writes its feed hold: either it sees
  // the job over, or the job sees the request here. Returns whether stop() was called.
  bool endStreaming() {
    std::lock_guard lock(mutex);
    streaming = false;
    return stop_requested;
  }

  // The first stop() of a job: feed hold now (the job thread resets), then the request.
  void requestStop() noexcept {
    std::lock_guard lock(mutex);
    if (!streaming) {
      stop_pending = true;
      return;
    }
    if (stop_requested) return;
    stop_requested = true;
    try {
      if (transport->isOpen()) transport->write(std::string(1, kFeedHold), params.timeout_s);
    } catch (...) {
    }
  }

  void noteStatus(const StatusReport& report) {
    std::lock_guard lock(mutex);
    status = report;
    if (!report.work_offset.empty()) {
      work_offset = report.work_offset;
      offset_source = "WCO";
    }
  }

  StatusReport lastStatus() const {
    std::lock_guard lock(mutex);
    return status;
  }

  std::vector<double> position() const {
    std::lock_guard lock(mutex);
    return dispatch::workPosition(status, work_offset);
  }

  void setWorkOffset(std::vector<double> offset, std::string source) {
    std::lock_guard lock(mutex);
    work_offset = std::move(offset);
    offset_source = std::move(source);
  }

  std::vector<double> workOffset() const {
    std::lock_guard lock(mutex);
    return work_offset;
  }

  std::string workOffsetSource() const {
    std::lock_guard lock(mutex);
    return offset_source;
  }

  // `$#`'s G54 + G92; empty when the answer lacks them.
  std::vector<double> readWorkOffset() {
    const Answer answer = command("$#");
    return answer.final.kind == ResponseKind::Ok ? workOffsetOf(parseParameters(answer.lines))
                                                 : std::vector<double>{};
  }

  // What arrives within timeout_s, classified; status reports are noted on the way.
  std::vector<Response> receive(double timeout_s) {
    const std::string bytes = transport->read(timeout_s);
    if (bytes.empty()) return {};
    last_byte = Clock::now();
    std::vector<Response> responses;
    for (const auto& line : splitter.feed(bytes)) {
      responses.push_back(classifyResponse(line));
      if (responses.back().kind != ResponseKind::Status) continue;
      if (const auto report = parseStatusReport(line)) noteStatus(*report);
    }
    return responses;
  }

  // Polls `?` until a status report arrives; a banner that comes by is kept in `banner`.
  StatusReport awaitStatus(double timeout_s, std::string* banner = nullptr) {
    const auto deadline = after(timeout_s);
    auto next_poll = Clock::now();
    std::string said;  // the last line that was not a status report, for the error
    auto saying = [&] { return said.empty() ? std::string() : " (it said `" + said + "`)"; };
    try {
      while (Clock::now() < deadline) {
        if (Clock::now() >= next_poll) {
          write(std::string(1, kStatusQuery));
          next_poll = after(params.status_interval_s);
        }
        for (const auto& response : receive(std::min(secondsUntil(next_poll), kLoopSliceS))) {
          if (response.kind == ResponseKind::Banner && banner) *banner = response.text;
          if (response.kind == ResponseKind::Status)
            if (const auto report = parseStatusReport(response.text)) return *report;
          if (!response.text.empty()) said = response.text;
        }
      }
    } catch (const DispatchError& error) {
      throw DispatchError(error.what() + saying());
    }
    throw DispatchError(
        "no status report from " + transport->describe() + " within " + seconds(timeout_s) +
        (said.empty() ? ": is a GRBL 1.1 controller there, at the right baud?" : saying()));
  }

  using Answer = CommandAnswer;

  // Sends a line and collects its answer up to ok / error / alarm.
  Answer command(const std::string& line, double wait_s = 0) {
    write(line + "\n");
    const double limit_s = wait_s > 0 ? wait_s : params.timeout_s;
    const auto deadline = after(limit_s);
    Answer answer;
    while (Clock::now() < deadline) {
      for (auto& response : receive(std::min(secondsUntil(deadline), kLoopSliceS))) {
        const ResponseKind kind = response.kind;
        if (kind == ResponseKind::Ok || kind == ResponseKind::Error ||
            kind == ResponseKind::Alarm) {
          answer.final = std::move(response);
          return answer;
        }
        if (kind == ResponseKind::Message || kind == ResponseKind::Other)
          answer.lines.push_back(response.text);
      }
    }
    throw DispatchError("no answer to `" + line + "` from " + transport->describe() + " within " +
                        seconds(limit_s));
  }

  // Feed hold, then a soft reset, so that nothing queued moves; waits up to halt_settle_s for
  // the hold to finish first: a reset while moving raises ALARM:3 and loses position, a reset
  // from a completed hold keeps it. With `answering` (the controller talks), reads up to the
  // banner and the state after; returns the alarm the reset raised, if one was seen.
  std::optional<Response> halt(bool answering) {
    if (!tryWrite(std::string(1, kFeedHold))) return {};
    waitForHold();
    if (!tryWrite(std::string(1, kSoftReset)) || !answering) return {};
    const auto alarm = drainUntilBanner();
    try {
      awaitStatus(std::min(1.0, params.timeout_s));  // the state the reset left, for the result
    } catch (const DispatchError&) {
    }
    return alarm;
  }

  void waitForHold() {
    const auto deadline = after(params.halt_settle_s);
    auto next_poll = Clock::now();
    bool reported_after_hold = false;
    while (Clock::now() < deadline) {
      if (Clock::now() >= next_poll && tryWrite(std::string(1, kStatusQuery)))
        next_poll = after(kLoopSliceS);
      try {
        for (const auto& response : receive(std::min(secondsUntil(deadline), kLoopSliceS))) {
          if (response.kind != ResponseKind::Status) continue;
          // The first report may predate the hold; judge the ones after it.
          if (reported_after_hold && !isMoving(lastStatus())) return;
          reported_after_hold = true;
        }
      } catch (const DispatchError&) {
        return;
      }
    }
  }

  // Discards the answers to lines the reset flushed, up to the new banner; the alarm the
  // reset raised, if any.
  std::optional<Response> drainUntilBanner() {
    const auto deadline = after(std::min(kResetBannerS, params.timeout_s));
    std::optional<Response> alarm;
    try {
      while (Clock::now() < deadline)
        for (auto& response : receive(std::min(secondsUntil(deadline), kLoopSliceS))) {
          if (response.kind == ResponseKind::Alarm) alarm = std::move(response);
          if (response.kind == ResponseKind::Banner) return alarm;
        }
    } catch (const DispatchError&) {
    }
    return alarm;
  }
};

// One run of stream(): the character count, the lines in flight and the result so far.
struct Streamer::Impl::Job {
  Job(Impl& streamer, const std::vector<std::string>& job_lines, const ProgressCallback& report)
      : s(streamer), lines(job_lines), progress(report), bound(streamer.info.rx_bound_bytes) {}

  Impl& s;
  const std::vector<std::string>& lines;
  const ProgressCallback& progress;
  const int bound;

  StreamResult result;
  std::deque<long> in_flight;  ///< Indices of sent lines not yet answered, oldest first.
  int unacked_bytes = 0;
  long next = 0;         ///< The next line to send.
  int idle_reports = 0;  ///< Consecutive Idle reports since the last ok.
  std::string callback_error;
  std::string halt_note;  ///< What the halt itself caused, for the error text.
  Clock::time_point start = Clock::now();
  Clock::time_point next_poll = Clock::now();
  Clock::time_point last_progress = Clock::now();

  long total() const { return static_cast<long>(lines.size()); }
  bool drained() const { return next == total() && in_flight.empty(); }
  int cost(long index) const {
    return static_cast<int>(lines[static_cast<std::size_t>(index)].size()) + 1;
  }

  StreamResult run() {
    try {
      while (true) {
        if (s.stop_requested) return cancel();
        sendWhatFits();
        pollStatus();
        for (const auto& response : s.receive(std::min(secondsUntil(next_poll), kLoopSliceS)))
          if (auto ended = handle(response)) return *ended;
        // Two reports: a controller may answer Idle just before its cycle starts.
        if (drained() && idle_reports >= 2) return finish(Outcome::Done, "");
        if (secondsSince(s.last_byte) > s.params.timeout_s) return timeout();
        if (!reportProgress(false)) {
          halt(true);
          return finish(Outcome::Failed, "the progress callback threw: " + callback_error);
        }
      }
    } catch (const DispatchError& error) {
      return lost(error.what());
    }
  }

  void sendWhatFits() {
    while (next < total() && unacked_bytes + cost(next) <= bound) {
      s.write(lines[static_cast<std::size_t>(next)] + "\n");
      in_flight.push_back(next);
      unacked_bytes += cost(next);
      result.max_unacked_bytes = std::max(result.max_unacked_bytes, unacked_bytes);
      result.lines_sent = ++next;
    }
  }

  void pollStatus() {
    if (Clock::now() < next_poll) return;
    s.write(std::string(1, kStatusQuery));
    next_poll = after(s.params.status_interval_s);
  }

  std::optional<StreamResult> handle(const Response& response) {
    switch (response.kind) {
      case ResponseKind::Ok:
        return acknowledge();
      case ResponseKind::Error:
        return rejected(response);
      case ResponseKind::Alarm:
        return alarm(response);
      case ResponseKind::Status:
        return status();
      case ResponseKind::Banner:
        return finish(Outcome::Failed, "the controller reset during the job (`" + response.text +
                                           "`): reset pressed, or it rebooted");
      default:
        return {};
    }
  }

  std::optional<StreamResult> acknowledge() {
    if (in_flight.empty()) {
      halt(true);
      return finish(Outcome::Failed,
                    "`ok` with no line in flight: is another program talking to the controller?");
    }
    result.last_acked_line = in_flight.front();
    unacked_bytes -= cost(in_flight.front());
    in_flight.pop_front();
    idle_reports = 0;
    return {};
  }

  std::optional<StreamResult> rejected(const Response& response) {
    result.error_line = in_flight.empty() ? -1 : in_flight.front();
    result.error_code = response.code;
    halt(true);
    return finish(Outcome::Failed, "line " + std::to_string(result.error_line) +
                                       quoted(lines, result.error_line) +
                                       " was rejected: " + describeResponse(response));
  }

  std::optional<StreamResult> alarm(const Response& response) {
    result.alarm_code = response.code;
    halt(true);
    return finish(Outcome::Failed, describeResponse(response) + " after line " +
                                       std::to_string(result.last_acked_line) +
                                       quoted(lines, result.last_acked_line));
  }

  std::optional<StreamResult> status() {
    const MachineState state = s.lastStatus().state;
    if (state == MachineState::Alarm) {
      halt(true);
      return finish(Outcome::Failed, "the controller went into Alarm after line " +
                                         std::to_string(result.last_acked_line));
    }
    const bool finished = state == MachineState::Idle || state == MachineState::Check;
    idle_reports = drained() && finished ? idle_reports + 1 : 0;
    return {};
  }

  StreamResult cancel() {
    halt(true);
    return finish(Outcome::Cancelled,
                  "stopped by request after line " + std::to_string(result.last_acked_line));
  }

  StreamResult timeout() {
    halt(false);  // it may still listen, though it does not answer
    return finish(Outcome::Failed, "no byte from " + s.transport->describe() + " for " +
                                       seconds(s.params.timeout_s) + " with " +
                                       std::to_string(in_flight.size()) + " lines in flight");
  }

  StreamResult lost(const std::string& why) {
    s.close();
    return finish(Outcome::Failed, "connection lost: " + why);
  }

  void halt(bool answering) {
    if (const auto alarm = s.halt(answering))
      halt_note = "; the reset raised " + describeResponse(*alarm);
  }

  StreamResult finish(Outcome outcome, std::string error) {
    // A stop() too late to cancel the job left a feed hold behind; the reset clears it.
    if (s.endStreaming() && outcome != Outcome::Cancelled) halt(true);
    result.outcome = outcome;
    result.error = std::move(error) + halt_note;
    result.position = s.position();
    result.state = s.lastStatus().state;
    result.elapsed_s = secondsSince(start);
    reportProgress(true);
    return result;
  }

  // False when the callback threw: a caller's bug must still stop the arm.
  bool reportProgress(bool final) {
    if (!progress || (!final && secondsSince(last_progress) < s.params.status_interval_s))
      return true;
    last_progress = Clock::now();
    try {
      progress({result.last_acked_line + 1, total(), s.position(), s.lastStatus().state});
      return true;
    } catch (const std::exception& error) {
      callback_error = error.what();
    } catch (...) {
      callback_error = "an exception not derived from std::exception";
    }
    return false;
  }
};

Streamer::Streamer(std::unique_ptr<Transport> transport, StreamerParams params)
    : impl_(std::make_unique<Impl>()) {
  if (!transport) throw DispatchError("Streamer needs a transport");
  validateParams(params);
  impl_->transport = std::move(transport);
  impl_->params = params;
}

Streamer::~Streamer() = default;

const ControllerInfo& Streamer::info() const { return impl_->info; }

StatusReport Streamer::lastStatus() const { return impl_->lastStatus(); }

ControllerInfo Streamer::connect() {
  Impl& s = *impl_;
  if (!s.isOpen()) s.transport->connect(s.params.timeout_s);
  try {
    return s.wake();
  } catch (...) {
    s.close();  // the next connect() starts afresh
    throw;
  }
}

// Wakes the controller (docs/dispatch.md, "Waking the controller") and reads its buffer size.
ControllerInfo Streamer::Impl::wake() {
  splitter = LineSplitter();
  info = ControllerInfo{};
  if (params.reset_on_connect) write(std::string(1, kSoftReset));
  info.status = awaitStatus(params.timeout_s, &info.banner);
  info.build = parseBuildInfo(command("$I").lines);
  const int reported = info.build.rx_buffer_bytes.value_or(0);
  // An override may shrink the bound, never raise it past what the controller reports: an
  // overflowing receive buffer drops bytes and can splice two lines into a valid third.
  const int known = reported >= 2 ? reported : 128;
  info.rx_buffer_bytes =
      params.rx_buffer_bytes > 0
          ? (reported >= 2 ? std::min(params.rx_buffer_bytes, reported) : params.rx_buffer_bytes)
          : known;
  info.rx_bound_bytes = info.rx_buffer_bytes - 1;
  // The pose is read in work coordinates, whatever the report carries ($10) and whether it
  // carries WCO this time (every 10-30 reports): else `$#` says the offset.
  if (!info.status.work_offset.empty()) {
    info.work_offset = info.status.work_offset;
    info.offset_source = "WCO";
  } else if (!info.status.work_pos.empty()) {
    info.offset_source = "WPos";
  } else {
    info.work_offset = readWorkOffset();
    info.offset_source = info.work_offset.empty() ? "" : "$#";
  }
  setWorkOffset(info.work_offset, info.offset_source);
  info.work_pos = dispatch::workPosition(info.status, info.work_offset);
  woken = true;
  return info;
}

namespace {

// Everything that makes a job impossible is found here, before a byte of it is sent.
void checkLines(const std::vector<std::string>& lines, const ControllerInfo& info,
                bool check_axes) {
  const std::string axes = controllerAxes(info.build);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string where = "line " + std::to_string(i) + " (`" + lines[i] + "`)";
    if (const auto c = forbiddenCharacter(lines[i]))
      throw DispatchError(where + " holds " + describeByte(*c) +
                          ": '?', '!', '~' and control bytes act at once on a GRBL controller");
    if (static_cast<int>(lines[i].size()) + 1 > info.rx_bound_bytes)
      throw DispatchError(where + " is longer than the controller's receive buffer allows (" +
                          std::to_string(info.rx_bound_bytes - 1) + " characters)");
    if (!check_axes || axes.empty()) continue;
    for (const char axis : axesNamed(lines[i]))
      if (axes.find(axis) == std::string::npos)
        throw DispatchError(where + " moves axis " + std::string(1, axis) +
                            " but the controller has only " + axes);
  }
}

// Clears a flag when a scope ends, however it ends.
struct FlagGuard {
  std::atomic<bool>& flag;
  ~FlagGuard() { flag = false; }
};

}  // namespace

void Streamer::Impl::requireIdle() {
  StatusReport status = awaitStatus(params.timeout_s);
  if (status.state == MachineState::Alarm && params.unlock_alarm) {
    const auto answer = command("$X");
    if (answer.final.kind != ResponseKind::Ok)
      throw DispatchError("`$X` did not unlock " + transport->describe() + ": " +
                          describeResponse(answer.final));
    status = awaitStatus(params.timeout_s);
  }
  const std::string where = "the controller at " + transport->describe();
  if (status.state == MachineState::Alarm)
    throw DispatchError(where +
                        " is in Alarm: home it ($H) or unlock it ($X) first, or set "
                        "StreamerParams.unlock_alarm");
  if (status.state != MachineState::Idle && status.state != MachineState::Check)
    throw DispatchError(where + " is " + std::string(toString(status.state)) +
                        ", not Idle: a job starts from Idle");
}

StreamResult Streamer::stream(const std::vector<std::string>& lines,
                              const ProgressCallback& progress) {
  Impl& s = *impl_;
  if (!s.woken || !s.isOpen()) throw DispatchError("not connected: call Streamer::connect() first");
  std::vector<std::string> prepared;
  prepared.reserve(lines.size());
  for (const auto& line : lines) prepared.push_back(trimmed(line));
  checkLines(prepared, s.info, s.params.check_axes);
  const auto cancelled = [] {
    StreamResult result;
    result.outcome = Outcome::Cancelled;
    result.error = "stopped before the job started: nothing was sent";
    return result;
  };
  {
    // A stop while the job was made ready cancels it, whatever state the controller is in.
    std::lock_guard lock(s.mutex);
    if (std::exchange(s.stop_pending, false)) return cancelled();
  }
  s.requireIdle();

  {
    // Under the mutex stop() takes: a stop that came before this point cancels the job.
    std::lock_guard lock(s.mutex);
    if (std::exchange(s.stop_pending, false)) return cancelled();
    s.stop_requested = false;
    s.streaming = true;
  }
  FlagGuard guard{s.streaming};
  s.last_byte = Clock::now();
  Impl::Job job(s, prepared, progress);
  return job.run();
}

CommandAnswer Streamer::command(const std::string& line, double wait_s) {
  Impl& s = *impl_;
  if (!s.woken || !s.isOpen()) throw DispatchError("not connected: call Streamer::connect() first");
  if (s.streaming) throw DispatchError("a job is streaming: `" + line + "` must wait");
  if (const auto c = forbiddenCharacter(line))
    throw DispatchError("`" + line + "` holds " + describeByte(*c) + ", which acts at once");
  return s.command(trimmed(line), wait_s);
}

StatusReport Streamer::queryStatus() {
  Impl& s = *impl_;
  if (!s.woken || !s.isOpen()) throw DispatchError("not connected: call Streamer::connect() first");
  return s.awaitStatus(s.params.timeout_s);
}

std::vector<double> Streamer::workOffset(bool refresh) {
  Impl& s = *impl_;
  if (refresh) {
    if (!s.woken || !s.isOpen())
      throw DispatchError("not connected: call Streamer::connect() first");
    if (auto offset = s.readWorkOffset(); !offset.empty()) s.setWorkOffset(std::move(offset), "$#");
  }
  return s.workOffset();
}

std::string Streamer::workOffsetSource() const { return impl_->workOffsetSource(); }

std::vector<double> Streamer::workPosition() const { return impl_->position(); }

void Streamer::reset() {
  Impl& s = *impl_;
  if (!s.woken || !s.isOpen()) throw DispatchError("not connected: call Streamer::connect() first");
  if (s.streaming) throw DispatchError("a job is streaming: stop it instead");
  s.write(std::string(1, kSoftReset));
  s.drainUntilBanner();
  s.awaitStatus(s.params.timeout_s);
}

bool Streamer::cancelJog() { return impl_->tryWrite(std::string(1, kJogCancel)); }

bool Streamer::hold() { return impl_->tryWrite(std::string(1, kFeedHold)); }

bool Streamer::resume() { return impl_->tryWrite(std::string(1, kCycleResume)); }

void Streamer::stop() { impl_->requestStop(); }

bool Streamer::halt() {
  Impl& s = *impl_;
  if (s.streaming) {
    s.requestStop();
    return true;
  }
  // Between lines nothing waits for the hold to settle: the reset stops a jog or homing now.
  return s.tryWrite(std::string(1, kFeedHold)) && s.tryWrite(std::string(1, kSoftReset));
}

}  // namespace shufa::dispatch
