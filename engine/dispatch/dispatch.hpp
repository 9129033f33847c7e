// Dispatch: streaming a G-code joint program to a GRBL 1.1 controller (grbl, grblHAL,
// FluidNC) over TCP or a serial port. Joints J1-J6 are the axes X Y Z A B C, in degrees. Flow
// control is GRBL's character counting; a job stops at the first error, alarm, timeout or
// lost connection and never resends a line (docs/dispatch.md). Times in seconds.
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace shufa::dispatch {

class DispatchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------------------------
// Transports

/// Where a controller is: `tcp://HOST:PORT` (a name, an IPv4 address or a bracketed IPv6 one)
/// or `serial:///dev/DEVICE?baud=115200` (baud optional, 115200 by default).
struct TransportUrl {
  enum class Scheme { Tcp, Serial };
  Scheme scheme = Scheme::Tcp;
  std::string host;    ///< Tcp only.
  int port = 0;        ///< Tcp only, 1-65535.
  std::string device;  ///< Serial only: an absolute path.
  int baud = 115200;   ///< Serial only: a standard rate (bauds()).
};

/// Parses a URL; throws DispatchError saying what is wrong (unknown scheme, missing port,
/// unsupported baud, unknown option) and what a good one looks like.
TransportUrl parseTransportUrl(const std::string& url);

/// The serial rates a serial URL accepts: the standard termios ones from 1200 to 921600.
const std::vector<int>& bauds();

/// A byte stream to a controller. One thread reads; writes must be serialized by the caller
/// (Streamer does), and may run on another thread than reads.
class Transport {
 public:
  virtual ~Transport() = default;
  /// Opens the connection; throws DispatchError naming the URL and the cause.
  virtual void connect(double timeout_s) = 0;
  virtual bool isOpen() const = 0;
  /// Writes every byte or throws DispatchError (closed, failed, no progress for timeout_s).
  virtual void write(std::string_view bytes, double timeout_s) = 0;
  /// The bytes that arrive within timeout_s (returns as soon as any do; "" when none did);
  /// throws DispatchError when the peer closed the connection or it failed.
  virtual std::string read(double timeout_s) = 0;
  virtual void close() = 0;
  /// The URL, for messages.
  virtual std::string describe() const = 0;
};

/// A transport for the URL, not yet connected; throws DispatchError for a bad URL.
std::unique_ptr<Transport> makeTransport(const std::string& url);
/// makeTransport(url), connected (TCP: TCP_NODELAY; serial: raw 8N1, no flow control).
std::unique_ptr<Transport> openTransport(const std::string& url, double timeout_s = 5);

// ---------------------------------------------------------------------------------------------
// Controller responses. Total functions: any input, never throw, bounded work per line.

enum class ResponseKind {
  Ok,       ///< `ok`: the oldest unacknowledged line was parsed into the planner.
  Error,    ///< `error:N`: the oldest unacknowledged line was rejected.
  Alarm,    ///< `ALARM:N`: the controller stopped and locked itself.
  Status,   ///< `<...>`, the answer to `?`.
  Message,  ///< `[...]`: `$I`, `$G`, `[MSG:...]` and other bracketed lines.
  Banner,   ///< `Grbl 1.1h ['$' for help]`, `GrblHAL 1.1f ...`: the controller (re)started.
  Other,    ///< Anything else, the empty line included.
};

struct Response {
  ResponseKind kind = ResponseKind::Other;
  int code = 0;      ///< Error and Alarm: N (0 when it is not a number, as in grbl 0.9).
  std::string text;  ///< The line, without trailing CR, LF and spaces.
};

/// Classifies one line from the controller.
Response classifyResponse(std::string_view line);

/// What GRBL 1.1 error and alarm codes mean, in a few words; "unknown ..." for other codes
/// (grblHAL and FluidNC add some).
std::string_view errorMeaning(int code);
std::string_view alarmMeaning(int code);
/// `error:22 (undefined feed rate)`, `ALARM:2 (soft limit: ...)`.
std::string describeResponse(const Response& response);

enum class MachineState { Unknown, Idle, Run, Hold, Jog, Alarm, Door, Check, Home, Sleep };
std::string_view toString(MachineState state);

/// A status report: `<Hold:0|MPos:1.000,2.000,3.000,4.000|Bf:15,128|FS:0,0|...>`.
struct StatusReport {
  MachineState state = MachineState::Unknown;
  int substate = -1;                       ///< Hold:0/1 and Door:0-3; -1 when absent.
  std::vector<double> machine_pos;         ///< MPos, one value per axis; empty when absent.
  std::vector<double> work_pos;            ///< WPos, when the controller reports it instead.
  std::vector<double> work_offset;         ///< WCO (reported now and then).
  std::optional<int> planner_blocks_free;  ///< Bf, first field.
  std::optional<int> rx_bytes_free;        ///< Bf, second field.
  std::optional<double> feed;              ///< FS or F, first field.
  std::optional<double> spindle;           ///< FS, second field.
  std::optional<long> line_number;         ///< Ln.
};

/// Parses `<...>`; nullopt when the line is not a status report with a known state.
/// Unknown fields are skipped; a malformed known field is left unset.
std::optional<StatusReport> parseStatusReport(std::string_view line);

/// The machine position of a report: MPos, else WPos + WCO (the report's or `last_offset`),
/// else WPos; empty when it holds none.
std::vector<double> machinePosition(const StatusReport& report,
                                    const std::vector<double>& last_offset = {});

/// The joints in work coordinates (the pose jobs are written in): WPos, else MPos minus the
/// work offset (the report's WCO, else `last_offset`); empty when neither can be had.
std::vector<double> workPosition(const StatusReport& report,
                                 const std::vector<double>& last_offset = {});

/// What `$#` says: `[G54:0.000,60.000,-90.000,30.000]`, `[G92:...]`, ... by name (G54-G59,
/// G28, G30, G92, TLO); lines that are not parameters are ignored.
std::map<std::string, std::vector<double>> parseParameters(const std::vector<std::string>& lines);

/// The work offset that `$#` implies for G54 (the coordinate system shufa writes in): G54
/// plus G92, axis by axis; empty when either is missing.
std::vector<double> workOffsetOf(const std::map<std::string, std::vector<double>>& parameters);

/// What `$$` says: `$110=500.000` as {110, 500}; malformed lines are skipped.
std::map<int, double> parseSettings(const std::vector<std::string>& lines);

/// What `$I` says: `[VER:1.1h.20190830:]`, `[OPT:V,15,128]` (grbl: codes, planner blocks, rx
/// bytes), `[OPT:VNML+,100,1024,4,0]` (grblHAL: ..., axes, ...), `[AXS:4:XYZA]`.
struct BuildInfo {
  std::string version;       ///< `1.1h.20190830`.
  std::string option_codes;  ///< `V`, `VNML+`.
  std::optional<int> planner_blocks;
  std::optional<int> rx_buffer_bytes;
  std::optional<int> axis_count;  ///< AXS, else OPT's fourth field.
  std::string axis_letters;       ///< `XYZA` from AXS; empty when not reported.
  std::string firmware;           ///< `[FIRMWARE:grblHAL]`.
};

/// Reads what it knows from the lines of a `$I` answer, ignoring the rest.
BuildInfo parseBuildInfo(const std::vector<std::string>& lines);

/// Splits a byte stream into lines (LF ends one, CR is dropped); a line longer than
/// `max_line_bytes` is cut there so that garbage cannot grow memory. Bytes that are not
/// printable ASCII come out escaped as \xNN.
class LineSplitter {
 public:
  explicit LineSplitter(std::size_t max_line_bytes = 1024) : max_line_bytes_(max_line_bytes) {}
  /// The lines that `bytes` completes.
  std::vector<std::string> feed(std::string_view bytes);

 private:
  std::size_t max_line_bytes_;
  std::string partial_;
  bool overlong_ = false;
};

// ---------------------------------------------------------------------------------------------
// Streaming

/// Single-byte realtime commands: not buffered, not acknowledged, acted on at once.
inline constexpr char kStatusQuery = '?';
inline constexpr char kFeedHold = '!';
inline constexpr char kCycleResume = '~';
inline constexpr char kSoftReset = '\x18';
inline constexpr char kJogCancel = '\x85';

struct StreamerParams {
  double timeout_s = 5;            ///< Fail when no byte at all arrives for this long.
  double status_interval_s = 0.2;  ///< `?` period; progress reports at most this often.
  int rx_buffer_bytes = 0;         ///< Controller receive buffer; 0: `$I`'s, else 128. A
                                   ///< larger value than `$I` reports is cut to it.
  bool reset_on_connect = false;   ///< Soft reset on connect (clears a previous sender's
                                   ///< queue; loses position if the arm was moving).
  bool unlock_alarm = false;       ///< `$X` when stream() finds the controller in Alarm,
                                   ///< instead of refusing.
  bool check_axes = true;          ///< Refuse a job naming axes the controller lacks.
  double halt_settle_s = 1.0;      ///< After `!`, wait at most this for the hold to
                                   ///< complete before the soft reset, keeping position.
};

/// What the controller said when connect() woke it.
struct ControllerInfo {
  std::string banner;  ///< Empty when none arrived (grbl does not repeat it).
  BuildInfo build;
  int rx_buffer_bytes = 128;  ///< Used for flow control (params override, `$I`, 128).
  int rx_bound_bytes = 127;   ///< Most unacknowledged bytes ever in flight: rx - 1.
  StatusReport status;        ///< The first status report.
  /// The work offset (WPos = MPos - offset): the report's WCO, else `$#`'s G54 + G92; empty
  /// when the controller reports WPos and no WCO.
  std::vector<double> work_offset;
  std::string offset_source;     ///< "WCO", "$#" or "WPos" (reported directly).
  std::vector<double> work_pos;  ///< The joints in work coordinates: what jobs are checked from.
};

/// A command's answer: the lines before the final response (`[...]`, `$N=V`), and that.
struct CommandAnswer {
  std::vector<std::string> lines;
  Response final;
  bool ok() const { return final.kind == ResponseKind::Ok; }
};

enum class Outcome { Done, Failed, Cancelled };
std::string_view toString(Outcome outcome);

/// How a job ended.
struct StreamResult {
  Outcome outcome = Outcome::Failed;
  std::string error;             ///< Why it failed or was cancelled; empty when done.
  long last_acked_line = -1;     ///< Index of the last line answered ok before the end; -1.
  long error_line = -1;          ///< Index of the line answered error:N; -1 when none.
  int error_code = 0;            ///< N of error:N.
  int alarm_code = 0;            ///< N of ALARM:N.
  long lines_sent = 0;           ///< Lines written (each at most once), from index 0.
  int max_unacked_bytes = 0;     ///< Most bytes in flight at any time (<= rx bound).
  std::vector<double> position;  ///< Last known joints in work coordinates (degrees).
  MachineState state = MachineState::Unknown;  ///< Last known state.
  double elapsed_s = 0;
};

/// Progress, reported from the streaming thread.
struct Progress {
  long lines_acked = 0;
  long lines_total = 0;
  std::vector<double> position;  ///< Joints in work coordinates (degrees).
  MachineState state = MachineState::Unknown;
};
using ProgressCallback = std::function<void(const Progress&)>;

/// Streams jobs to one controller. connect() and stream() run on one thread; hold(),
/// resume() and stop() may be called from any thread at any time.
class Streamer {
 public:
  explicit Streamer(std::unique_ptr<Transport> transport, StreamerParams params = {});
  ~Streamer();
  Streamer(const Streamer&) = delete;
  Streamer& operator=(const Streamer&) = delete;

  /// Connects the transport if needed and wakes the controller: polls `?` until a status
  /// report (or the banner) arrives, then asks `$I` for the receive buffer. Throws
  /// DispatchError when nothing answers within timeout_s.
  ControllerInfo connect();

  /// Sends the job, one line per element (no newlines; trailing spaces and CR are dropped),
  /// and returns once the controller reports Idle after the last ok, or the job failed or
  /// was cancelled. Throws DispatchError, before sending anything, when not connected, when a
  /// line cannot be sent (too long, a realtime character, a missing axis) or when the
  /// controller is not Idle (Alarm: see unlock_alarm).
  StreamResult stream(const std::vector<std::string>& lines, const ProgressCallback& progress = {});

  /// Sends one line outside a job (`$$`, `$X`, `G10 L20 P1 ...`, `$J=...`) and returns its
  /// answer; throws DispatchError when not connected, while a job streams, or when no
  /// answer comes within timeout_s (`wait_s` when given: a homing cycle takes longer).
  CommandAnswer command(const std::string& line, double wait_s = 0);
  /// A fresh status report (polls `?`); the work offset is noted when it carries WCO.
  StatusReport queryStatus();
  /// The work offset known now, read again from `$#` when `refresh` (after G10, G92, $H).
  std::vector<double> workOffset(bool refresh = false);
  /// Where the work offset known now was read: "WCO" (a status report), "$#", or "" (none).
  std::string workOffsetSource() const;
  /// The joints in work coordinates from the last status report and the known work offset.
  std::vector<double> workPosition() const;

  /// Feed hold (`!`) / resume (`~`) / jog cancel (0x85) now; false when not connected.
  bool hold();
  bool resume();
  bool cancelJog();
  /// Soft reset (0x18) outside a job, then waits for the banner and a status report; throws
  /// DispatchError while a job streams or when not connected.
  void reset();
  /// Ends the running job, cancelled: feed hold, then a soft reset. Called before stream(),
  /// the next stream() sends nothing and returns Cancelled.
  void stop();
  /// Emergency stop from any thread: stop() while a job streams; otherwise (a jog, a homing
  /// cycle, a command) a feed hold and a soft reset at once. False when not connected.
  bool halt();

  /// What connect() found; read it on the thread that calls connect().
  const ControllerInfo& info() const;
  /// The most recent status report.
  StatusReport lastStatus() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// For each line of a job, the planned time (s) at which the controller has run it: the sum
/// of the G93 (inverse-time) moves' 60 / F up to and including it. G94 moves add nothing
/// (their time depends on the controller), so the first move of a shufa job is not counted.
std::vector<double> plannedLineTimes(const std::vector<std::string>& lines);

/// Writes a job file (one line each, LF), whole or not at all: a temporary file renamed
/// over `path`. Throws DispatchError naming the path.
void writeGcodeFile(const std::vector<std::string>& lines, const std::string& path);

}  // namespace shufa::dispatch
