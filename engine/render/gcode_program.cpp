#include <cmath>
#include <cstdlib>
#include <numbers>
#include <sstream>

#include "render/render.hpp"

namespace shufa::render {
namespace {

constexpr double kRad = std::numbers::pi / 180;
constexpr double kLongestMove_s = 3600;

std::string where(size_t line) { return "G-code line " + std::to_string(line + 1) + ": "; }

/// One G1 line's axis values (degrees, by axis index) and feed; nullopt entries unset.
struct Motion {
  std::vector<std::optional<double>> axes = std::vector<std::optional<double>>(6);
  double feed = 0;  // F; 0 when the line has none (every F this reads must be > 0)
};

int axisIndex(char letter) {
  static const std::string kAxes = "XYZABC";
  const size_t at = kAxes.find(letter);
  return at == std::string::npos ? -1 : static_cast<int>(at);
}

}  // namespace

control::JointProgram programFromGcode(const std::vector<std::string>& lines,
                                       const control::Arm& arm, const control::Board& board,
                                       std::vector<int>* waypoint_of_line) {
  if (waypoint_of_line) waypoint_of_line->clear();
  const size_t joints = arm.joints.size();
  if (joints == 0 || joints > 6) throw RenderError("G-code carries 1 to 6 joints");
  control::JointProgram program;
  program.arm_name = arm.name;
  program.board = board;
  bool inverse_time = false;
  int character = -1, stroke = -1, job_stroke = -1;
  std::vector<double> q_deg;
  for (size_t n = 0; n < lines.size(); ++n) {
    if (waypoint_of_line && n > 0)
      waypoint_of_line->push_back(static_cast<int>(program.waypoints.size()) - 1);
    std::string line = lines[n];
    if (const size_t comment = line.find(';'); comment != std::string::npos) {
      int c = 0, s = 0, k = 0;
      const int read = std::sscanf(line.c_str() + comment,
                                   "; character %d stroke %d, job stroke %d", &c, &s, &k);
      if (read >= 2) {
        character = c - 1;
        stroke = s - 1;
        job_stroke = read == 3 ? k - 1 : -1;
      }
      line.resize(comment);
    }
    std::istringstream words(line);
    std::string word;
    Motion motion;
    bool is_motion = false;
    while (words >> word) {
      const char letter = static_cast<char>(std::toupper(static_cast<unsigned char>(word[0])));
      char* end = nullptr;
      const double value = std::strtod(word.c_str() + 1, &end);
      if (word.size() < 2 || *end != '\0' || !std::isfinite(value))
        throw RenderError(where(n) + "cannot read \"" + word + "\"");
      if (letter == 'G') {
        if (value == 93)
          inverse_time = true;
        else if (value == 94)
          inverse_time = false;
        else if (value == 1)
          is_motion = true;
        else if (value != 21 && value != 90)
          throw RenderError(where(n) + "unsupported " + word);
      } else if (letter == 'M') {
        if (value != 2 && value != 30) throw RenderError(where(n) + "unsupported " + word);
      } else if (letter == 'F') {
        motion.feed = value;
      } else if (const int axis = axisIndex(letter); axis >= 0) {
        motion.axes[axis] = value;
      } else {
        throw RenderError(where(n) + "unsupported word \"" + word + "\"");
      }
    }
    if (!is_motion) continue;
    if (q_deg.empty()) q_deg.assign(joints, 0);
    for (size_t j = 0; j < 6; ++j) {
      if (!motion.axes[j]) continue;
      if (j >= joints) throw RenderError(where(n) + "axis for a joint the arm does not have");
      q_deg[j] = *motion.axes[j];
    }
    if (program.waypoints.empty()) {
      for (size_t j = 0; j < joints; ++j)
        if (!motion.axes[j]) throw RenderError(where(n) + "the first move must give every axis");
      if (inverse_time)
        throw RenderError(where(n) + "the first move must be G94 (feed per minute)");
      program.first_move_feed_deg_min = motion.feed;
    } else if (!inverse_time) {
      throw RenderError(where(n) + "moves after the first must be G93 (inverse time)");
    }
    control::Waypoint w;
    for (double deg : q_deg) w.q_rad.push_back(deg * kRad);
    if (!program.waypoints.empty()) {
      const double feed = motion.feed;
      if (!(feed > 0)) throw RenderError(where(n) + "a G93 move needs F > 0");
      w.duration_s = 60 / feed;
      if (w.duration_s > kLongestMove_s) throw RenderError(where(n) + "a move longer than an hour");
      program.duration_s += w.duration_s;
    }
    w.tip_mm = control::forwardKinematics(arm, w.q_rad).translation();
    const Eigen::Vector3d offset = w.tip_mm - board.origin_mm;
    w.board_mm = {offset.dot(board.right), offset.dot(board.down)};
    w.height_mm = -offset.dot(board.intoBoard());
    // 0.001 degree steps move the tip by microns: within that of the surface counts as touching.
    w.pen_down = w.height_mm <= 1e-3;
    if (w.pen_down) {
      w.character = character;
      w.stroke = stroke;
      w.job_stroke = job_stroke;
    }
    program.waypoints.push_back(std::move(w));
  }
  if (waypoint_of_line && !lines.empty())
    waypoint_of_line->push_back(static_cast<int>(program.waypoints.size()) - 1);
  if (program.waypoints.empty()) throw RenderError("the G-code has no moves");
  return program;
}

}  // namespace shufa::render
