// Lift, park, resume and jog targets from wherever the arm is.
#include "control/recovery.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
constexpr double kMaxJump_rad = 10 * kDeg;  // As solveJoints: larger steps flip the arm.
constexpr double kClearance_mm = 1;         // A lifted move keeps the tip this far off.
constexpr double kLiftStep_mm = 1;

std::string formatted(const char* format, double a, double b = 0, double c = 0) {
  char text[200];
  std::snprintf(text, sizeof text, format, a, b, c);
  return text;
}

Waypoint waypointFor(const Arm& arm, const Board& board, const std::vector<double>& q_rad) {
  const TipOnBoard tip = tipOnBoard(arm, board, q_rad);
  Waypoint w;
  w.board_mm = tip.board_mm;
  w.height_mm = tip.height_mm;
  w.pen_down = tip.height_mm <= 0;
  w.tip_mm = forwardKinematics(arm, q_rad).translation();
  w.q_rad = q_rad;
  return w;
}

bool jumps(const std::vector<double>& a, const std::vector<double>& b) {
  for (size_t j = 0; j < a.size() && j < b.size(); ++j)
    if (std::abs(a[j] - b[j]) > kMaxJump_rad) return true;
  return false;
}

/// Joint values for `tip_mm` near `previous`: the planner's inverse, else (when it would flip
/// the arm, as for a pose whose last link a jog tilted) the numeric one keeping the tool's
/// direction.
std::optional<std::vector<double>> solveNear(const Arm& arm, const Board& board,
                                             const Eigen::Vector3d& tip_mm,
                                             const std::vector<double>& previous) {
  if (auto q = inverseKinematics(arm, tip_mm, board.intoBoard(), previous);
      q && !jumps(*q, previous))
    return q;
  const Eigen::Vector3d tool_x = forwardKinematics(arm, previous).linear().col(0);
  if (auto q = inverseNumeric(arm, tip_mm, tool_x, previous); q && !jumps(*q, previous)) return q;
  return std::nullopt;
}

/// Appends the straight tip line from the last waypoint to (to, height), solved step by step.
void appendTipLine(const Arm& arm, const Board& board, std::vector<Waypoint>& path, cv::Point2d to,
                   double height_mm, double step_mm, const char* what) {
  const Waypoint from = path.back();
  const double distance = std::hypot(cv::norm(to - from.board_mm), height_mm - from.height_mm);
  const int count = std::max(1, static_cast<int>(std::ceil(distance / step_mm)));
  for (int k = 1; k <= count; ++k) {
    const double t = static_cast<double>(k) / count;
    const cv::Point2d at = from.board_mm + (to - from.board_mm) * t;
    const double height = from.height_mm + (height_mm - from.height_mm) * t;
    const auto q = solveNear(arm, board, board.pointAt(at, height), path.back().q_rad);
    if (!q)
      throw PlanError(std::string(what) +
                      formatted(": board (%.1f, %.1f) mm, %.1f mm off the board, is out of reach "
                                "within the joint limits",
                                at.x, at.y, height));
    path.push_back(waypointFor(arm, board, *q));
  }
}

void appendJointMove(const Arm& arm, const Board& board, std::vector<Waypoint>& path,
                     const std::vector<double>& to_rad, const char* what) {
  const double lowest = lowestHeight(arm, board, path.back().q_rad, to_rad);
  if (lowest < kClearance_mm) {
    char text[200];
    std::snprintf(text, sizeof text,
                  " would bring the tip %.1f mm %s the board: jog the arm clear first",
                  std::abs(lowest), lowest < 0 ? "through" : "near");
    throw PlanError(what + std::string(text));
  }
  path.push_back(waypointFor(arm, board, to_rad));
}

void requireWithinRanges(const Arm& arm, const std::vector<double>& q_rad, const char* whose) {
  if (const std::string problem = rangeProblem(arm, q_rad); !problem.empty())
    throw PlanError(std::string(whose) + ": " + problem);
}

/// The lift every recovery starts with: the pose it starts from, then straight up to the
/// travel height when lower.
std::vector<Waypoint> liftFrom(const Arm& arm, const Board& board,
                               const std::vector<double>& from_rad, double travel_height_mm) {
  requireWithinRanges(arm, from_rad, "the arm's position");
  std::vector<Waypoint> path = {waypointFor(arm, board, from_rad)};
  if (path.back().height_mm < travel_height_mm)
    appendTipLine(arm, board, path, path.back().board_mm, travel_height_mm, kLiftStep_mm,
                  "lifting the pen");
  for (auto& w : path) w.pen_down = false;  // lifting writes nothing
  return path;
}

/// Timed and checked as planJob does; throws PlanError when preflight fails.
JointProgram finished(const Arm& arm, const PlanParams& params, std::vector<Waypoint> path) {
  JointProgram program;
  program.arm_name = arm.name;
  program.board = params.board;
  quantizeJoints(arm, path);
  for (auto& w : path) {
    const Waypoint exact = waypointFor(arm, params.board, w.q_rad);
    w.board_mm = exact.board_mm;
    w.height_mm = exact.height_mm;
    w.tip_mm = exact.tip_mm;
  }
  program.waypoints = std::move(path);
  program.duration_s = timeParameterize(arm, program.waypoints, params.tip_speeds);
  double slowest_deg_s = std::numeric_limits<double>::infinity();
  for (const auto& joint : arm.joints)
    slowest_deg_s = std::min(slowest_deg_s, joint.max_velocity_rad_s / kDeg);
  program.first_move_feed_deg_min = slowest_deg_s * 60 * params.first_move_velocity_ratio;
  if (const Preflight check = preflight(arm, params.board, program); !check.ok)
    throw PlanError("preflight failed: " + check.message);
  return program;
}

double travelHeight(const Arm& arm, const PlanParams& params) {
  return arm.pen.lift_mm + params.approach_mm;
}

}  // namespace

double lowestHeight(const Arm& arm, const Board& board, const std::vector<double>& from_rad,
                    const std::vector<double>& to_rad) {
  double largest_step_deg = 0;
  for (size_t j = 0; j < from_rad.size() && j < to_rad.size(); ++j)
    largest_step_deg = std::max(largest_step_deg, std::abs(to_rad[j] - from_rad[j]) / kDeg);
  const int steps = std::max(200, static_cast<int>(std::ceil(largest_step_deg * 4)));
  double lowest = std::numeric_limits<double>::infinity();
  std::vector<double> q(from_rad.size());
  for (int k = 0; k <= steps; ++k) {
    for (size_t j = 0; j < q.size(); ++j)
      q[j] = from_rad[j] + (to_rad[j] - from_rad[j]) * k / steps;
    lowest = std::min(lowest, tipOnBoard(arm, board, q).height_mm);
  }
  return lowest;
}

JointProgram parkProgram(const Arm& arm, const std::vector<double>& from_rad,
                         const PlanParams& params, const std::vector<double>& to_rad) {
  const std::vector<double>& home = to_rad.empty() ? arm.home_rad : to_rad;
  requireWithinRanges(arm, home, "the park pose");
  std::vector<Waypoint> path = liftFrom(arm, params.board, from_rad, travelHeight(arm, params));
  appendJointMove(arm, params.board, path, home, "the way to the park pose");
  return finished(arm, params, std::move(path));
}

namespace {

/// Each waypoint's stroke in the whole job (its job_stroke, else the order in which its
/// character-and-stroke pair first appears); -1 while travelling.
std::vector<int> jobStrokes(const std::vector<Waypoint>& waypoints) {
  std::map<std::pair<int, int>, int> order;
  std::vector<int> strokes;
  for (const auto& w : waypoints) {
    if (w.stroke < 0) {
      strokes.push_back(-1);
    } else if (w.job_stroke >= 0) {
      strokes.push_back(w.job_stroke);
    } else {
      const auto [at, added] =
          order.emplace(std::pair{w.character, w.stroke}, static_cast<int>(order.size()));
      strokes.push_back(at->second);
    }
  }
  return strokes;
}

}  // namespace

int strokeCount(const JointProgram& program) {
  const std::vector<int> strokes = jobStrokes(program.waypoints);
  return strokes.empty() ? 0 : *std::max_element(strokes.begin(), strokes.end()) + 1;
}

JointProgram resumeProgram(const Arm& arm, const JointProgram& job,
                           const std::vector<double>& from_rad, int from_stroke,
                           const PlanParams& params) {
  const int strokes = strokeCount(job);
  if (from_stroke < 0 || from_stroke >= strokes)
    throw PlanError("the job has strokes 1 to " + std::to_string(strokes) + ", not " +
                    std::to_string(from_stroke + 1));
  const auto& w = job.waypoints;
  const std::vector<int> job_strokes = jobStrokes(w);
  const size_t first = static_cast<size_t>(
      std::find(job_strokes.begin(), job_strokes.end(), from_stroke) - job_strokes.begin());
  // Back up the job's own descent onto the stroke: the highest point straight above it.
  size_t entry = first;
  while (entry > 0 && w[entry - 1].height_mm > w[entry].height_mm &&
         cv::norm(w[entry - 1].board_mm - w[first].board_mm) < 0.05)
    --entry;
  const double travel_height_mm = travelHeight(arm, params);
  std::vector<Waypoint> path = liftFrom(arm, params.board, from_rad, travel_height_mm);
  appendTipLine(arm, params.board, path, w[entry].board_mm, travel_height_mm,
                params.travel_sample_mm, "travelling to the stroke");
  appendTipLine(arm, params.board, path, w[entry].board_mm, w[entry].height_mm, params.sample_mm,
                "descending to the stroke");
  path.pop_back();  // the job's own entry waypoint follows, exactly as planned
  path.insert(path.end(), w.begin() + static_cast<long>(entry), w.end());
  return finished(arm, params, std::move(path));
}

std::optional<std::vector<double>> jogTarget(const Arm& arm, const Board& board,
                                             const std::vector<double>& from_rad,
                                             const cv::Point2d& delta_board_mm,
                                             double delta_height_mm) {
  // Solved along the way in small steps, so that the end is on the same branch as the start.
  const TipOnBoard at = tipOnBoard(arm, board, from_rad);
  const double distance = std::hypot(cv::norm(delta_board_mm), delta_height_mm);
  const int steps = std::max(1, static_cast<int>(std::ceil(distance / kLiftStep_mm)));
  std::optional<std::vector<double>> q = from_rad;
  for (int k = 1; k <= steps && q; ++k) {
    const double t = static_cast<double>(k) / steps;
    q = solveNear(
        arm, board,
        board.pointAt(at.board_mm + delta_board_mm * t, at.height_mm + delta_height_mm * t), *q);
  }
  return q;
}

std::string checkJointMove(const Arm& arm, const Board& board, const std::vector<double>& from_rad,
                           const std::vector<double>& to_rad) {
  try {
    requireWithinRanges(arm, to_rad, "the move's end");
  } catch (const PlanError& error) {
    return error.what();
  }
  const double start_mm = tipOnBoard(arm, board, from_rad).height_mm;
  const double lowest_mm = lowestHeight(arm, board, from_rad, to_rad);
  if (lowest_mm < -arm.pen.max_depth_mm && lowest_mm < start_mm - 1e-6)
    return formatted(
        "the move would take the tip %.1f mm into the board; the pen presses at most %.1f mm",
        -lowest_mm, arm.pen.max_depth_mm);
  return {};
}

}  // namespace shufa::control
