// JSON point lists and browser Pointer Events recordings. nlohmann::json keeps no source
// positions, so a SAX pass over the same text first notes the line of every element of the
// point (or event) array and of every top-level key; errors then name the line at fault.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "gesture/gesture.hpp"

namespace shufa::gesture {
namespace {

using nlohmann::json;

/// A char iterator that records how far the parser has read, so that a SAX callback knows
/// the position of the token it was just given.
class TrackingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  TrackingIterator(const char* at, const char** read_up_to) : at_(at), read_up_to_(read_up_to) {}
  reference operator*() const { return *at_; }
  TrackingIterator& operator++() {
    *read_up_to_ = ++at_;
    return *this;
  }
  TrackingIterator operator++(int) {
    TrackingIterator before = *this;
    ++*this;
    return before;
  }
  bool operator==(const TrackingIterator& other) const { return at_ == other.at_; }
  bool operator!=(const TrackingIterator& other) const { return at_ != other.at_; }

 private:
  const char* at_;
  const char** read_up_to_;
};

/// 1-based line of each byte offset.
class LineIndex {
 public:
  explicit LineIndex(const std::string& text) {
    for (size_t i = 0; i < text.size(); ++i) {
      if (text[i] == '\n') newlines_.push_back(i);
    }
  }
  int lineOf(size_t offset) const {
    return 1 + static_cast<int>(std::lower_bound(newlines_.begin(), newlines_.end(), offset) -
                                newlines_.begin());
  }

 private:
  std::vector<size_t> newlines_;
};

/// Lines of the elements of the root array ("" key) or of an array under a top-level key,
/// and of the top-level keys themselves.
struct SourceLines {
  std::map<std::string, std::vector<int>> elements;
  std::map<std::string, int> keys;
  std::optional<std::pair<int, std::string>> syntax_error;
};

class LineSax : public nlohmann::json_sax<json> {
 public:
  LineSax(const std::string& text, const char** read_up_to, SourceLines& out)
      : begin_(text.data()), read_up_to_(read_up_to), index_(text), out_(out) {}

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(false); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_object() override { return close(); }
  bool end_array() override { return close(); }
  bool key(string_t& name) override {
    stack_.back().key = name;
    if (stack_.size() == 1) out_.keys[name] = line();
    return true;
  }
  bool parse_error(std::size_t, const std::string&,
                   const nlohmann::detail::exception& error) override {
    out_.syntax_error = {line(), shortMessage(error.what())};
    return false;
  }

 private:
  struct Container {
    bool is_array = false;
    std::string key;
  };

  int line() const {
    const size_t read = *read_up_to_ - begin_;
    return index_.lineOf(read == 0 ? 0 : read - 1);  // the last character read
  }
  /// Records the element if it belongs to the root array or to an array that is the value of
  /// a top-level key.
  void recordElement() {
    if (stack_.empty() || !stack_.back().is_array) return;
    if (stack_.size() == 1) out_.elements[""].push_back(line());
    if (stack_.size() == 2 && !stack_[0].is_array) out_.elements[stack_[0].key].push_back(line());
  }
  bool value() {
    recordElement();
    return true;
  }
  bool open(bool is_array) {
    recordElement();
    stack_.push_back({is_array, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }
  static std::string shortMessage(const std::string& what) {
    // "[json.exception.parse_error.101] parse error at line 3, column 5: syntax error ..."
    const auto colon = what.find(": ");
    return colon == std::string::npos ? what : what.substr(colon + 2);
  }

  const char* begin_;
  const char** read_up_to_;
  LineIndex index_;
  SourceLines& out_;
  std::vector<Container> stack_;
};

struct Document {
  json value;
  SourceLines lines;
};

Document parseDocument(std::istream& in, const std::string& name) {
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw GestureError(name, 1, "empty file");
  }
  Document document;
  const char* read_up_to = text.data();
  LineSax sax(text, &read_up_to, document.lines);
  const TrackingIterator first(text.data(), &read_up_to);
  const TrackingIterator last(text.data() + text.size(), &read_up_to);
  if (!json::sax_parse(first, last, &sax)) {
    const auto& error = document.lines.syntax_error;
    throw GestureError(name, error ? error->first : 1,
                       "invalid JSON: " + (error ? error->second : std::string("parse failed")));
  }
  document.value = json::parse(text);
  return document;
}

/// Line of element `index` of the array under `key` ("" for a root array); 1 if unknown.
int elementLine(const SourceLines& lines, const std::string& key, size_t index) {
  const auto found = lines.elements.find(key);
  if (found == lines.elements.end() || index >= found->second.size()) return 1;
  return found->second[index];
}

int keyLine(const SourceLines& lines, const std::string& key) {
  const auto found = lines.keys.find(key);
  return found == lines.keys.end() ? 1 : found->second;
}

/// A required or optional finite number member of a point or event object.
std::optional<double> member(const json& object, const char* key, bool required,
                             const std::string& name, int line, const std::string& what) {
  const auto found = object.find(key);
  if (found == object.end() || found->is_null()) {
    if (required) throw GestureError(name, line, what + ": missing \"" + key + "\"");
    return std::nullopt;
  }
  if (!found->is_number()) {
    throw GestureError(name, line, what + ": \"" + key + "\" is not a number");
  }
  const double value = found->get<double>();
  if (!std::isfinite(value)) {
    throw GestureError(name, line, what + ": \"" + key + "\" is not finite");
  }
  return value;
}

void checkPenRanges(const Sample& sample, const std::string& name, int line,
                    const std::string& what) {
  if (sample.pressure && (*sample.pressure < 0 || *sample.pressure > 1)) {
    throw GestureError(name, line, what + ": pressure outside 0..1");
  }
  for (const auto& tilt : {sample.tilt_x_deg, sample.tilt_y_deg}) {
    if (tilt && std::abs(*tilt) > 90) {
      throw GestureError(name, line, what + ": tilt outside -90..90 degrees");
    }
  }
}

void appendIncreasing(Trajectory& trajectory, const Sample& sample, const std::string& name,
                      int line, const std::string& what) {
  if (!trajectory.samples.empty() && !(sample.time_s > trajectory.samples.back().time_s)) {
    std::ostringstream reason;
    reason << what << ": time " << sample.time_s << " s does not increase (previous "
           << trajectory.samples.back().time_s << " s)";
    throw GestureError(name, line, reason.str());
  }
  trajectory.samples.push_back(sample);
}

void checkEnough(const Trajectory& trajectory, const std::string& name, int line) {
  if (trajectory.samples.size() < 2) {
    throw GestureError(
        name, line,
        "too few samples: " + std::to_string(trajectory.samples.size()) + " (need at least 2)");
  }
}

Sample jsonPoint(const json& point, const std::string& name, int line, const std::string& what) {
  if (!point.is_object()) throw GestureError(name, line, what + " is not an object");
  Sample sample;
  sample.time_s = *member(point, "t", true, name, line, what);
  sample.x = *member(point, "x", true, name, line, what);
  sample.y = *member(point, "y", true, name, line, what);
  sample.z = member(point, "z", false, name, line, what);
  sample.pressure = member(point, "pressure", false, name, line, what);
  sample.tilt_x_deg = member(point, "tilt_x", false, name, line, what);
  sample.tilt_y_deg = member(point, "tilt_y", false, name, line, what);
  checkPenRanges(sample, name, line, what);
  return sample;
}

/// The "units" and "y_down" members of a point list object, checked.
void readPointListHeader(const Document& document, const std::string& name,
                         Trajectory& trajectory) {
  const json& root = document.value;
  if (const auto units = root.find("units"); units != root.end()) {
    static const std::set<std::string> kUnits = {"m", "cm", "mm", "px"};
    if (!units->is_string() || !kUnits.count(units->get<std::string>())) {
      throw GestureError(name, keyLine(document.lines, "units"),
                         "\"units\" must be one of \"m\", \"cm\", \"mm\", \"px\"");
    }
    trajectory.units = units->get<std::string>();
  }
  if (const auto y_down = root.find("y_down"); y_down != root.end()) {
    if (!y_down->is_boolean()) {
      throw GestureError(name, keyLine(document.lines, "y_down"), "\"y_down\" must be a boolean");
    }
    trajectory.y_down = y_down->get<bool>();
  }
}

const std::set<std::string> kPointerTypes = {"mouse", "pen", "touch"};

std::string eventString(const json& event, const char* key, const std::string& name, int line,
                        const std::string& what) {
  const auto found = event.find(key);
  if (found == event.end() || !found->is_string()) {
    throw GestureError(name, line, what + ": missing string \"" + key + "\"");
  }
  return found->get<std::string>();
}

/// A pointer event as a sample: t from milliseconds to seconds, tiltX/tiltY kept.
Sample pointerSample(const json& event, const std::string& name, int line,
                     const std::string& what) {
  Sample sample;
  sample.time_s = *member(event, "t", true, name, line, what) / 1000;
  sample.x = *member(event, "x", true, name, line, what);
  sample.y = *member(event, "y", true, name, line, what);
  sample.pressure = member(event, "pressure", false, name, line, what);
  sample.tilt_x_deg = member(event, "tiltX", false, name, line, what);
  sample.tilt_y_deg = member(event, "tiltY", false, name, line, what);
  checkPenRanges(sample, name, line, what);
  return sample;
}

std::optional<double> pointerId(const json& event) {
  const auto found = event.find("pointerId");
  if (found == event.end() || !found->is_number()) return std::nullopt;
  return found->get<double>();
}

}  // namespace

Trajectory readPointsJson(std::istream& in, const std::string& name) {
  const Document document = parseDocument(in, name);
  const json& root = document.value;
  Trajectory trajectory{"json", "px", true, "", {}};
  const json* points = &root;
  std::string key;  // where the point array sits, for its lines
  if (root.is_object()) {
    readPointListHeader(document, name, trajectory);
    const auto found = root.find("points");
    if (found == root.end() || !found->is_array()) {
      throw GestureError(name, keyLine(document.lines, "points"),
                         "expected an array \"points\" (or a bare array of points)");
    }
    points = &*found;
    key = "points";
  } else if (!root.is_array()) {
    throw GestureError(name, 1, "expected an object with \"points\" or an array of points");
  }
  for (size_t i = 0; i < points->size(); ++i) {
    const int line = elementLine(document.lines, key, i);
    const std::string what = "point " + std::to_string(i);
    appendIncreasing(trajectory, jsonPoint((*points)[i], name, line, what), name, line, what);
  }
  checkEnough(trajectory, name, key.empty() ? 1 : keyLine(document.lines, "points"));
  return trajectory;
}

Trajectory readPointerEvents(std::istream& in, const std::string& name) {
  const Document document = parseDocument(in, name);
  const json& root = document.value;
  const auto events = root.is_object() ? root.find("events") : root.end();
  if (!root.is_object() || events == root.end() || !events->is_array()) {
    throw GestureError(name, root.is_object() ? keyLine(document.lines, "events") : 1,
                       "expected an object with an array \"events\"");
  }
  Trajectory trajectory{"pointer", "px", true, "", {}};
  bool down = false;
  std::optional<double> id;  // the pointer that went down; others (a second finger) ignored
  for (size_t i = 0; i < events->size(); ++i) {
    const json& event = (*events)[i];
    const int line = elementLine(document.lines, "events", i);
    const std::string what = "event " + std::to_string(i);
    if (!event.is_object()) throw GestureError(name, line, what + " is not an object");
    const std::string type = eventString(event, "type", name, line, what);
    if (!down && type != "pointerdown") continue;
    if (down && (pointerId(event) != id ||
                 (type != "pointermove" && type != "pointerup" && type != "pointercancel"))) {
      continue;
    }
    if (type == "pointercancel") {
      throw GestureError(name, line, what + ": pointercancel before pointerup");
    }
    if (!down) {
      trajectory.pointer_type = eventString(event, "pointerType", name, line, what);
      if (!kPointerTypes.count(trajectory.pointer_type)) {
        throw GestureError(name, line,
                           what + ": unknown pointerType '" + trajectory.pointer_type + "'");
      }
      id = pointerId(event);
      down = true;
    }
    appendIncreasing(trajectory, pointerSample(event, name, line, what), name, line, what);
    if (type == "pointerup") {
      checkEnough(trajectory, name, line);
      return trajectory;
    }
  }
  // The last event's line: where a recording cut short stops.
  const int end = events->empty() ? keyLine(document.lines, "events")
                                  : elementLine(document.lines, "events", events->size() - 1);
  if (!down) throw GestureError(name, end, "no pointerdown event");
  throw GestureError(name, end, "no pointerup after the pointerdown (recording cut short?)");
}

}  // namespace shufa::gesture
