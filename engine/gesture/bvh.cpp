// BVH motion capture: the hierarchy parsed into joints, every frame's joint positions found by
// forward kinematics, and the right arm picked out by joint name.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>

#include "gesture/gesture.hpp"

namespace shufa::gesture {
namespace {

struct Token {
  std::string text;
  int line = 0;
};

/// Whitespace-separated tokens with their line; braces are tokens of their own even when a
/// file writes "ROOT Hips{" without a space.
std::vector<Token> tokenize(std::istream& in) {
  std::vector<Token> tokens;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    std::string current;
    auto flush = [&] {
      if (!current.empty()) tokens.push_back({current, line});
      current.clear();
    };
    for (char c : text) {
      if (std::isspace(static_cast<unsigned char>(c))) {
        flush();
      } else if (c == '{' || c == '}') {
        flush();
        tokens.push_back({std::string(1, c), line});
      } else {
        current += c;
      }
    }
    flush();
  }
  return tokens;
}

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

// The position channels come first, in axis order: localTransform() indexes by them.
enum class Channel { kXpos, kYpos, kZpos, kXrot, kYrot, kZrot };

struct Joint {
  std::string name;
  int parent = -1;
  int line = 0;
  cv::Vec3d offset;
  std::vector<Channel> channels;
  size_t first_channel = 0;  // index of its first value in a frame line
  std::optional<cv::Vec3d> end_site;
  std::vector<int> children;
};

/// Recursive-descent reader over the token list; throws with the line of the token at fault.
class Parser {
 public:
  Parser(std::vector<Token> tokens, const std::string& name)
      : tokens_(std::move(tokens)), name_(name) {}

  bool atEnd() const { return pos_ >= tokens_.size(); }
  const Token& peek() const {
    if (atEnd()) fail(endLine(), "file ends early");
    return tokens_[pos_];
  }
  Token take() {
    Token token = peek();
    ++pos_;
    return token;
  }
  Token expect(const std::string& keyword) {
    const Token token = take();
    if (lower(token.text) != lower(keyword)) {
      fail(token.line, "expected '" + keyword + "', found '" + token.text + "'");
    }
    return token;
  }
  double number(const std::string& what) {
    const Token token = take();
    return toNumber(token, what);
  }
  double toNumber(const Token& token, const std::string& what) const {
    const char* begin = token.text.data();
    const char* end = begin + token.text.size();
    if (begin != end && *begin == '+') ++begin;  // from_chars refuses a leading '+'.
    double value = 0;
    const auto [ptr, ec] = std::from_chars(begin, end, value);
    if (ec != std::errc() || ptr != end || begin == end) {
      fail(token.line, what + " is not a number ('" + token.text + "')");
    }
    if (!std::isfinite(value)) fail(token.line, what + " is not finite ('" + token.text + "')");
    return value;
  }
  cv::Vec3d vector3(const std::string& what) {
    const double x = number(what), y = number(what), z = number(what);
    return {x, y, z};
  }
  int endLine() const { return tokens_.empty() ? 1 : tokens_.back().line + 1; }
  [[noreturn]] void fail(int line, const std::string& reason) const {
    throw GestureError(name_, line, reason);
  }
  /// Tokens from here on, grouped by line: the frame lines of the MOTION section.
  std::vector<std::vector<Token>> remainingLines() {
    std::vector<std::vector<Token>> lines;
    for (; !atEnd(); ++pos_) {
      if (lines.empty() || lines.back().back().line != tokens_[pos_].line) lines.emplace_back();
      lines.back().push_back(tokens_[pos_]);
    }
    return lines;
  }

 private:
  std::vector<Token> tokens_;
  std::string name_;
  size_t pos_ = 0;
};

Channel parseChannel(const Token& token, const Parser& parser) {
  static const std::pair<const char*, Channel> kNames[] = {
      {"xposition", Channel::kXpos}, {"yposition", Channel::kYpos}, {"zposition", Channel::kZpos},
      {"xrotation", Channel::kXrot}, {"yrotation", Channel::kYrot}, {"zrotation", Channel::kZrot}};
  for (const auto& [text, channel] : kNames) {
    if (lower(token.text) == text) return channel;
  }
  parser.fail(token.line, "unknown channel '" + token.text + "'");
}

void parseJoint(Parser& parser, std::vector<Joint>& joints, int parent, size_t& channel_count);

void parseEndSite(Parser& parser, Joint& joint) {
  parser.expect("Site");
  parser.expect("{");
  parser.expect("OFFSET");
  joint.end_site = parser.vector3("End Site offset");
  parser.expect("}");
}

/// After ROOT or JOINT: the name, then "{ OFFSET x y z CHANNELS n ... children }".
void parseJoint(Parser& parser, std::vector<Joint>& joints, int parent, size_t& channel_count) {
  const Token name = parser.take();
  // A skeleton is a few dozen joints; a runaway nesting would exhaust the stack.
  int depth = 0;
  for (int p = parent; p >= 0; p = joints[p].parent) ++depth;
  if (depth > 256) parser.fail(name.line, "joints nested more than 256 deep");
  const int index = static_cast<int>(joints.size());
  joints.push_back({name.text, parent, name.line, {}, {}, channel_count, std::nullopt, {}});
  if (parent >= 0) joints[parent].children.push_back(index);
  parser.expect("{");
  parser.expect("OFFSET");
  joints[index].offset = parser.vector3("OFFSET");
  if (lower(parser.peek().text) == "channels") {
    parser.take();
    const Token count = parser.take();
    const double n = parser.toNumber(count, "channel count");
    if (n < 0 || n > 6 || n != std::floor(n)) parser.fail(count.line, "bad channel count");
    for (int c = 0; c < static_cast<int>(n); ++c) {
      joints[index].channels.push_back(parseChannel(parser.take(), parser));
    }
    channel_count += joints[index].channels.size();
  }
  while (true) {
    const Token token = parser.take();
    const std::string keyword = lower(token.text);
    if (keyword == "}") return;
    if (keyword == "joint") {
      parseJoint(parser, joints, index, channel_count);
    } else if (keyword == "end") {
      parseEndSite(parser, joints[index]);
    } else {
      parser.fail(token.line, "expected JOINT, End Site or '}', found '" + token.text + "'");
    }
  }
}

cv::Matx44d translation(const cv::Vec3d& t) {
  return {1, 0, 0, t[0], 0, 1, 0, t[1], 0, 0, 1, t[2], 0, 0, 0, 1};
}

cv::Matx44d rotation(Channel axis, double degrees) {
  const double a = degrees * CV_PI / 180, c = std::cos(a), s = std::sin(a);
  switch (axis) {
    case Channel::kXrot:
      return {1, 0, 0, 0, 0, c, -s, 0, 0, s, c, 0, 0, 0, 0, 1};
    case Channel::kYrot:
      return {c, 0, s, 0, 0, 1, 0, 0, -s, 0, c, 0, 0, 0, 0, 1};
    default:
      return {c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  }
}

/// Standard BVH: local = translation(offset + position channels) * rotations in the declared
/// order (the first declared rotation is outermost), angles in degrees.
cv::Matx44d localTransform(const Joint& joint, const std::vector<double>& values) {
  cv::Vec3d position = joint.offset;
  cv::Matx44d rotations = cv::Matx44d::eye();
  for (size_t c = 0; c < joint.channels.size(); ++c) {
    const double value = values[joint.first_channel + c];
    const Channel channel = joint.channels[c];
    if (channel == Channel::kXpos || channel == Channel::kYpos || channel == Channel::kZpos) {
      position[static_cast<int>(channel)] += value;
    } else {
      rotations = rotations * rotation(channel, value);
    }
  }
  return translation(position) * rotations;
}

cv::Point3d apply(const cv::Matx44d& transform, const cv::Vec3d& point) {
  const cv::Vec4d p = transform * cv::Vec4d(point[0], point[1], point[2], 1);
  return {p[0], p[1], p[2]};
}

std::string baseName(const std::string& joint_name) {
  // Rigs exported with a namespace ("mixamorig:RightArm") keep the usual name after it.
  const auto colon = joint_name.rfind(':');
  return lower(colon == std::string::npos ? joint_name : joint_name.substr(colon + 1));
}

int findJoint(const std::vector<Joint>& joints, const std::vector<std::string>& names) {
  for (const auto& wanted : names) {
    for (size_t j = 0; j < joints.size(); ++j) {
      if (baseName(joints[j].name) == lower(wanted)) return static_cast<int>(j);
    }
  }
  return -1;
}

bool isBelow(const std::vector<Joint>& joints, int joint, int ancestor) {
  for (int j = joints[joint].parent; j >= 0; j = joints[j].parent) {
    if (j == ancestor) return true;
  }
  return false;
}

struct RightArm {
  int shoulder = -1, elbow = -1, hand = -1;
};

/// Shoulder, elbow and hand by name, in order of preference. "RightArm" comes before
/// "RightShoulder" because rigs that have both (CMU, Mixamo) use RightShoulder for the
/// collarbone and RightArm for the upper arm, whose root is the shoulder joint.
RightArm findRightArm(const std::vector<Joint>& joints, const Parser& parser, int line) {
  const std::vector<std::string> shoulder = {"RightArm", "RightShoulder", "RightUpArm"};
  const std::vector<std::string> elbow = {"RightForeArm", "RightElbow", "RightLowArm"};
  const std::vector<std::string> hand = {"RightHand", "RightWrist"};
  RightArm arm{findJoint(joints, shoulder), findJoint(joints, elbow), findJoint(joints, hand)};
  if (arm.shoulder < 0)
    parser.fail(line,
                "no right shoulder joint (RightArm, RightShoulder, "
                "RightUpArm) in the hierarchy");
  if (arm.elbow < 0)
    parser.fail(line,
                "no right elbow joint (RightForeArm, RightElbow, "
                "RightLowArm) in the hierarchy");
  if (arm.hand < 0) {
    parser.fail(line, "no right hand joint (RightHand, RightWrist) in the hierarchy");
  }
  if (!isBelow(joints, arm.elbow, arm.shoulder) || !isBelow(joints, arm.hand, arm.elbow)) {
    parser.fail(line, "joints " + joints[arm.shoulder].name + ", " + joints[arm.elbow].name + ", " +
                          joints[arm.hand].name + " do not form one arm chain");
  }
  return arm;
}

/// The hand's tip: its End Site, else the mean of its child joints (finger roots), else the
/// hand joint itself.
cv::Point3d handTip(const std::vector<Joint>& joints, const std::vector<cv::Matx44d>& global,
                    int hand) {
  const Joint& joint = joints[hand];
  if (joint.end_site) return apply(global[hand], *joint.end_site);
  if (joint.children.empty()) return apply(global[hand], {0, 0, 0});
  cv::Point3d sum;
  for (int child : joint.children) sum += apply(global[child], {0, 0, 0});
  return sum * (1.0 / joint.children.size());
}

ArmFrame armFrame(const std::vector<Joint>& joints, const RightArm& arm,
                  const std::vector<double>& values, double time_s, double units_per_metre) {
  std::vector<cv::Matx44d> global(joints.size());
  for (size_t j = 0; j < joints.size(); ++j) {  // parents come before their children
    const cv::Matx44d local = localTransform(joints[j], values);
    global[j] = joints[j].parent < 0 ? local : global[joints[j].parent] * local;
  }
  const double scale = 1 / units_per_metre;
  auto origin = [&](int j) { return apply(global[j], {0, 0, 0}) * scale; };
  return {time_s, origin(arm.shoulder), origin(arm.elbow), origin(arm.hand),
          handTip(joints, global, arm.hand) * scale};
}

}  // namespace

ArmTrack readBvh(std::istream& in, const std::string& name, double units_per_metre) {
  if (!(units_per_metre > 0) || !std::isfinite(units_per_metre)) {
    throw std::invalid_argument("readBvh: units_per_metre must be positive");
  }
  Parser parser(tokenize(in), name);
  if (parser.atEnd()) throw GestureError(name, 1, "empty file");
  parser.expect("HIERARCHY");
  parser.expect("ROOT");
  std::vector<Joint> joints;
  size_t channel_count = 0;
  parseJoint(parser, joints, -1, channel_count);
  const Token motion = parser.expect("MOTION");
  const RightArm arm = findRightArm(joints, parser, motion.line);

  const Token frames_token = parser.expect("Frames:");
  const double frames = parser.number("Frames");
  if (frames < 0 || frames != std::floor(frames) || frames > 1e8) {
    parser.fail(frames_token.line, "Frames is not a non-negative integer below 10^8");
  }
  parser.expect("Frame");
  const Token time_token = parser.expect("Time:");
  const double frame_time = parser.number("Frame Time");
  if (frame_time <= 0) parser.fail(time_token.line, "Frame Time must be positive");

  const auto lines = parser.remainingLines();
  const int end_line = parser.endLine();
  if (lines.size() < frames) {
    parser.fail(end_line, "file ends after " + std::to_string(lines.size()) + " of " +
                              std::to_string(static_cast<long>(frames)) + " frames");
  }
  if (lines.size() > frames) {
    parser.fail(lines[static_cast<size_t>(frames)].front().line,
                "more frame lines than Frames: " + std::to_string(static_cast<long>(frames)));
  }
  if (frames < 2) parser.fail(end_line, "too few frames (need at least 2)");

  ArmTrack track{"bvh", {}};
  for (size_t f = 0; f < lines.size(); ++f) {
    const int line = lines[f].front().line;
    if (lines[f].size() != channel_count) {
      parser.fail(line, "expected " + std::to_string(channel_count) + " channel values, found " +
                            std::to_string(lines[f].size()));
    }
    std::vector<double> values;
    for (size_t c = 0; c < lines[f].size(); ++c) {
      values.push_back(parser.toNumber(lines[f][c], "value " + std::to_string(c)));
    }
    track.frames.push_back(armFrame(joints, arm, values, f * frame_time, units_per_metre));
  }
  return track;
}

}  // namespace shufa::gesture
