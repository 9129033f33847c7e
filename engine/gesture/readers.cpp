// Line-based gesture formats: Kinect v1 / MSRC-12 .csv, Kinect v2 / NTU RGB+D .skeleton and CSV
// point lists. Every reader builds its whole result locally and returns it only when the file
// was read to the end without a fault, so a caller never sees half a recording.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "gesture/gesture.hpp"

namespace shufa::gesture {
namespace {

// Kinect v1 and v2 see about 4.5 m; anything beyond 10 m is a file in other units (mm, cm).
constexpr double kMaxKinectMetres = 10;
// One frame is not a motion; writingMotion() asks for more (GestureParams::min_frames).
constexpr int kMinFrames = 2;

struct Line {
  int number = 0;  // 1-based
  std::string text;
};

/// Next line that is not blank; "\r" of Windows line ends dropped. Counts every line read so
/// that error messages point at the real line of the file.
class LineReader {
 public:
  explicit LineReader(std::istream& in) : in_(in) {}
  std::optional<Line> next() {
    std::string text;
    while (std::getline(in_, text)) {
      ++number_;
      if (!text.empty() && text.back() == '\r') text.pop_back();
      if (text.find_first_not_of(" \t") != std::string::npos) return Line{number_, text};
    }
    return std::nullopt;
  }
  /// The line after the last one read: where a truncated file ran out.
  int endLine() const { return number_ + 1; }

 private:
  std::istream& in_;
  int number_ = 0;
};

std::vector<std::string> splitWhitespace(const std::string& text) {
  std::istringstream stream(text);
  std::vector<std::string> tokens;
  for (std::string token; stream >> token;) tokens.push_back(token);
  return tokens;
}

std::string trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t") - first + 1);
}

std::vector<std::string> splitCommas(const std::string& text) {
  std::vector<std::string> fields;
  std::string::size_type begin = 0;
  while (true) {
    const auto comma = text.find(',', begin);
    fields.push_back(trim(text.substr(begin, comma - begin)));
    if (comma == std::string::npos) return fields;
    begin = comma + 1;
  }
}

/// A finite number, or a GestureError naming the line and what the field was.
double parseNumber(const std::string& token, const std::string& name, int line,
                   const std::string& what) {
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (begin != end && *begin == '+') ++begin;  // from_chars refuses a leading '+'.
  double value = 0;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || begin == end) {
    throw GestureError(name, line, what + " is not a number ('" + token + "')");
  }
  if (!std::isfinite(value)) {
    throw GestureError(name, line, what + " is not finite ('" + token + "')");
  }
  return value;
}

int parseCount(const std::string& text, const std::string& name, int line,
               const std::string& what) {
  const auto tokens = splitWhitespace(text);
  if (tokens.size() != 1) {
    throw GestureError(
        name, line,
        "expected one number (" + what + "), found " + std::to_string(tokens.size()) + " values");
  }
  int value = 0;
  const auto& token = tokens[0];
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec != std::errc() || ptr != token.data() + token.size() || value < 0) {
    throw GestureError(name, line, what + " is not a non-negative integer ('" + token + "')");
  }
  return value;
}

std::vector<double> parseNumbers(const Line& line, const std::string& name, size_t expected,
                                 const std::string& what) {
  const auto tokens = splitWhitespace(line.text);
  if (tokens.size() != expected) {
    throw GestureError(name, line.number,
                       "expected " + std::to_string(expected) + " columns" +
                           (what.empty() ? "" : " (" + what + ")") + ", found " +
                           std::to_string(tokens.size()));
  }
  std::vector<double> values;
  values.reserve(tokens.size());
  for (size_t i = 0; i < tokens.size(); ++i) {
    values.push_back(parseNumber(tokens[i], name, line.number, "column " + std::to_string(i)));
  }
  return values;
}

void checkMetres(double value, const std::string& name, int line, const std::string& what) {
  if (std::abs(value) > kMaxKinectMetres) {
    std::ostringstream reason;
    reason << what << " is " << value
           << ": Kinect coordinates are metres (|value| <= " << kMaxKinectMetres
           << "), is the file in mm or cm?";
    throw GestureError(name, line, reason.str());
  }
}

void checkFrameCount(size_t frames, const std::string& name, int line,
                     const std::string& what = "frames") {
  if (frames < static_cast<size_t>(kMinFrames)) {
    throw GestureError(name, line,
                       "too few " + what + ": " + std::to_string(frames) + " (need at least " +
                           std::to_string(kMinFrames) + ")");
  }
}

// ---- MSRC-12

constexpr int kMsrcJoints = 20;
constexpr size_t kMsrcColumns = 1 + 4 * kMsrcJoints;  // time, then x y z w per joint

cv::Point3d msrcJoint(const std::vector<double>& row, int joint) {
  const size_t first = 1 + 4 * joint;
  return {row[first], row[first + 1], row[first + 2]};
}

double medianStep(const std::vector<double>& times) {
  std::vector<double> steps;
  for (size_t i = 1; i < times.size(); ++i) steps.push_back(times[i] - times[i - 1]);
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  return steps[steps.size() / 2];
}

/// Seconds per unit of the file's time column. MSRC-12 files are read as seconds; a median
/// step of 8..200 per frame (a Kinect's 5..120 Hz in milliseconds, ~33 at 30 Hz) means ms.
double msrcTimeScale(const std::vector<double>& times, const std::string& name, int line) {
  const double step = medianStep(times);
  if (step >= 0.008 && step <= 0.2) return 1;
  if (step >= 8 && step <= 200) return 0.001;
  std::ostringstream reason;
  reason << "median time step " << step
         << " per frame is neither seconds nor milliseconds at a Kinect's 5-120 Hz";
  throw GestureError(name, line, reason.str());
}

// ---- NTU RGB+D

constexpr int kNtuJoints = 25;
constexpr size_t kNtuBodyValues = 10;
constexpr size_t kNtuJointValues = 12;
constexpr double kNtuRateHz = 30;

struct NtuBody {
  double tracking_state = 0;
  std::vector<cv::Point3d> joints;
  std::vector<double> joint_states;
};

Line expectLine(LineReader& reader, const std::string& name, const std::string& what) {
  auto line = reader.next();
  if (!line) throw GestureError(name, reader.endLine(), "file ends early: expected " + what);
  return *line;
}

NtuBody readNtuBody(LineReader& reader, const std::string& name, const std::string& where) {
  NtuBody body;
  const Line info = expectLine(reader, name, "the body line of " + where);
  body.tracking_state = parseNumbers(info, name, kNtuBodyValues, "body info").back();
  const Line count_line = expectLine(reader, name, "the joint count of " + where);
  const int joints = parseCount(count_line.text, name, count_line.number, "joint count");
  if (joints != kNtuJoints) {
    throw GestureError(
        name, count_line.number,
        "expected " + std::to_string(kNtuJoints) + " joints, found " + std::to_string(joints));
  }
  for (int j = 0; j < kNtuJoints; ++j) {
    const Line line = expectLine(reader, name, "joint " + std::to_string(j) + " of " + where);
    const auto values = parseNumbers(line, name, kNtuJointValues, "joint");
    for (int axis = 0; axis < 3; ++axis) {
      checkMetres(values[axis], name, line.number, "coordinate " + std::to_string(axis));
    }
    body.joints.emplace_back(values[0], values[1], values[2]);
    body.joint_states.push_back(values[11]);
  }
  return body;
}

/// The first body Kinect reports as tracked (state 2), else the first body.
const NtuBody& firstTrackedBody(const std::vector<NtuBody>& bodies) {
  for (const auto& body : bodies) {
    if (body.tracking_state == 2) return body;
  }
  return bodies.front();
}

// ---- CSV point lists

const std::set<std::string> kPointColumns = {"t", "x", "y", "z", "pressure", "tilt_x", "tilt_y"};
const std::set<std::string> kUnits = {"m", "cm", "mm", "px"};

struct CsvLayout {
  std::map<std::string, size_t> column;  // name -> index
  size_t count = 0;
};

CsvLayout parseCsvHeader(const Line& line, const std::string& name) {
  CsvLayout layout;
  const auto fields = splitCommas(line.text);
  layout.count = fields.size();
  for (size_t i = 0; i < fields.size(); ++i) {
    std::string field = fields[i];
    std::transform(field.begin(), field.end(), field.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (!kPointColumns.count(field)) {
      throw GestureError(name, line.number,
                         "unknown column '" + fields[i] +
                             "' (expected t, x, y and optionally z, pressure, tilt_x, tilt_y)");
    }
    if (!layout.column.emplace(field, i).second) {
      throw GestureError(name, line.number, "column '" + field + "' appears twice");
    }
  }
  for (const char* required : {"t", "x", "y"}) {
    if (!layout.column.count(required)) {
      throw GestureError(name, line.number, std::string("missing column '") + required + "'");
    }
  }
  return layout;
}

/// "# units: mm" or "# y_down: false" before the header; other comments are ignored.
void applyCsvDirective(const Line& line, const std::string& name, Trajectory& trajectory) {
  const std::string body = trim(line.text.substr(line.text.find('#') + 1));
  const auto colon = body.find(':');
  if (colon == std::string::npos) return;
  const std::string key = trim(body.substr(0, colon));
  const std::string value = trim(body.substr(colon + 1));
  if (key == "units") {
    if (!kUnits.count(value)) {
      throw GestureError(name, line.number, "unknown units '" + value + "' (m, cm, mm, px)");
    }
    trajectory.units = value;
  } else if (key == "y_down") {
    if (value != "true" && value != "false") {
      throw GestureError(name, line.number, "y_down must be true or false, not '" + value + "'");
    }
    trajectory.y_down = value == "true";
  }
}

std::optional<double> optionalColumn(const CsvLayout& layout, const std::vector<double>& row,
                                     const std::string& column) {
  const auto found = layout.column.find(column);
  if (found == layout.column.end()) return std::nullopt;
  return row[found->second];
}

Sample csvSample(const CsvLayout& layout, const Line& line, const std::string& name) {
  const auto fields = splitCommas(line.text);
  if (fields.size() != layout.count) {
    throw GestureError(name, line.number,
                       "expected " + std::to_string(layout.count) + " columns, found " +
                           std::to_string(fields.size()));
  }
  std::vector<double> row;
  for (size_t i = 0; i < fields.size(); ++i) {
    row.push_back(parseNumber(fields[i], name, line.number, "column " + std::to_string(i)));
  }
  Sample sample;
  sample.time_s = row[layout.column.at("t")];
  sample.x = row[layout.column.at("x")];
  sample.y = row[layout.column.at("y")];
  sample.z = optionalColumn(layout, row, "z");
  sample.pressure = optionalColumn(layout, row, "pressure");
  sample.tilt_x_deg = optionalColumn(layout, row, "tilt_x");
  sample.tilt_y_deg = optionalColumn(layout, row, "tilt_y");
  if (sample.pressure && (*sample.pressure < 0 || *sample.pressure > 1)) {
    throw GestureError(name, line.number, "pressure outside 0..1");
  }
  for (const auto& tilt : {sample.tilt_x_deg, sample.tilt_y_deg}) {
    if (tilt && std::abs(*tilt) > 90) {
      throw GestureError(name, line.number, "tilt outside -90..90 degrees");
    }
  }
  return sample;
}

void checkIncreasing(double previous, double time, const std::string& name, int line) {
  if (!(time > previous)) {
    std::ostringstream reason;
    reason << "time " << time << " does not increase (previous " << previous << ")";
    throw GestureError(name, line, reason.str());
  }
}

}  // namespace

ArmTrack readMsrc12(std::istream& in, const std::string& name) {
  LineReader reader(in);
  std::vector<double> times;
  std::vector<int> line_numbers;
  ArmTrack track{"msrc12", {}};
  while (const auto line = reader.next()) {
    const auto row = parseNumbers(*line, name, kMsrcColumns, "time + 20 joints x 4");
    for (int j = 0; j < kMsrcJoints; ++j) {
      for (int axis = 0; axis < 3; ++axis) {
        const size_t column = 1 + 4 * j + axis;
        checkMetres(row[column], name, line->number, "column " + std::to_string(column));
      }
    }
    if (!times.empty()) checkIncreasing(times.back(), row[0], name, line->number);
    times.push_back(row[0]);
    line_numbers.push_back(line->number);
    // MSRC-12 (Kinect SDK v1) joints: 8 shoulder, 9 elbow, 10 wrist, 11 hand, all right.
    track.frames.push_back(
        {row[0], msrcJoint(row, 8), msrcJoint(row, 9), msrcJoint(row, 10), msrcJoint(row, 11)});
  }
  if (times.empty()) throw GestureError(name, 1, "empty file");
  checkFrameCount(track.frames.size(), name, reader.endLine());
  const double scale = msrcTimeScale(times, name, line_numbers[1]);
  for (auto& frame : track.frames) frame.time_s *= scale;
  return track;
}

ArmTrack readNtuSkeleton(std::istream& in, const std::string& name) {
  LineReader reader(in);
  const auto first = reader.next();
  if (!first) throw GestureError(name, 1, "empty file");
  const int frame_count = parseCount(first->text, name, first->number, "frame count");
  ArmTrack track{"ntu", {}};
  for (int f = 0; f < frame_count; ++f) {
    const std::string where =
        "frame " + std::to_string(f + 1) + " of " + std::to_string(frame_count);
    const Line count_line = expectLine(reader, name, "the body count of " + where);
    const int body_count = parseCount(count_line.text, name, count_line.number, "body count");
    std::vector<NtuBody> bodies;
    for (int b = 0; b < body_count; ++b) {
      bodies.push_back(readNtuBody(reader, name, "body " + std::to_string(b) + " of " + where));
    }
    if (bodies.empty()) continue;  // Nobody in view: a gap, the time axis keeps its place.
    const NtuBody& body = firstTrackedBody(bodies);
    // Kinect v2 joints: 8 shoulder, 9 elbow, 10 wrist, 11 hand (right). A joint in state 0
    // is not tracked and its position meaningless: treat the frame as a gap too.
    if (std::any_of(body.joint_states.begin() + 8, body.joint_states.begin() + 12,
                    [](double state) { return state == 0; })) {
      continue;
    }
    track.frames.push_back(
        {f / kNtuRateHz, body.joints[8], body.joints[9], body.joints[10], body.joints[11]});
  }
  if (const auto extra = reader.next()) {
    throw GestureError(name, extra->number,
                       "data after the " + std::to_string(frame_count) + " frames announced");
  }
  checkFrameCount(track.frames.size(), name, reader.endLine());
  return track;
}

Trajectory readPointsCsv(std::istream& in, const std::string& name) {
  LineReader reader(in);
  Trajectory trajectory{"csv", "px", true, "", {}};
  std::optional<Line> line = reader.next();
  for (; line && trim(line->text).front() == '#'; line = reader.next()) {
    applyCsvDirective(*line, name, trajectory);
  }
  if (!line) throw GestureError(name, 1, "empty file: no header line");
  const CsvLayout layout = parseCsvHeader(*line, name);
  while ((line = reader.next())) {
    const Sample sample = csvSample(layout, *line, name);
    if (!trajectory.samples.empty()) {
      checkIncreasing(trajectory.samples.back().time_s, sample.time_s, name, line->number);
    }
    trajectory.samples.push_back(sample);
  }
  checkFrameCount(trajectory.samples.size(), name, reader.endLine(), "samples");
  return trajectory;
}

}  // namespace shufa::gesture
