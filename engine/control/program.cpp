// Joint values, timing, the whole-job check and G-code for a tool path.
#include "control/plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
constexpr double kMinMove_s = 1e-3;   // No move is planned shorter (controllers' step time).
constexpr double kLimitSlack = 1e-6;  // Relative slack on the velocity and acceleration checks.
constexpr double kMaxJump_rad = 10 * kDeg;  // Larger steps between neighbours flip the arm.
// Moves are planned at this share of the limits, so that the 0.001 deg G-code rounding of a
// limiting joint's step (at least v_max x 1 ms) never takes it past them.
constexpr double kPlanningShare = 0.97;
constexpr double kAlongShare = 0.6, kTurnShare = 0.35;
// Joint values sit on G-code's 0.001 degree grid: up to 0.0005 deg per joint, about 0.01 mm
// at a metre's reach each.
constexpr double kTipTolerance_mm = 0.05;

std::string where(const Waypoint& w) {
  char text[160];
  if (w.stroke >= 0) {
    std::snprintf(text, sizeof text, "board (%.1f, %.1f) mm, character %d stroke %d", w.board_mm.x,
                  w.board_mm.y, w.character + 1, w.stroke + 1);
  } else {
    std::snprintf(text, sizeof text, "board (%.1f, %.1f) mm, %.1f mm off the board (travel)",
                  w.board_mm.x, w.board_mm.y, w.height_mm);
  }
  return text;
}

Preflight failure(const std::vector<Waypoint>& waypoints, size_t index, int joint,
                  const std::string& what) {
  const Waypoint& w = waypoints[index];
  Preflight result;
  result.ok = false;
  result.waypoint = static_cast<int>(index);
  result.board_mm = w.board_mm;
  result.character = w.character;
  result.stroke = w.stroke;
  result.joint = joint;
  result.message = what + " at " + where(w);
  return result;
}

/// The joint furthest beyond its range, or -1.
int jointBeyondLimits(const Arm& arm, const std::vector<double>& q) {
  for (size_t j = 0; j < q.size() && j < arm.joints.size(); ++j) {
    if (!(q[j] >= arm.joints[j].min_rad && q[j] <= arm.joints[j].max_rad)) {
      return static_cast<int>(j);
    }
  }
  return -1;
}

std::string jointRange(const Arm& arm, int j, double value_rad) {
  char text[160];
  std::snprintf(text, sizeof text, "joint %d at %.3f deg is outside [%.1f, %.1f] deg", j + 1,
                value_rad / kDeg, arm.joints[j].min_rad / kDeg, arm.joints[j].max_rad / kDeg);
  return text;
}

// Time parameterization over moves m (waypoint m to m + 1), each at rate r = 1 / duration.
struct Moves {
  std::vector<std::vector<double>> delta_rad;  // Per move, per joint.
  std::vector<double> rate;                    // 1 / s.
};

/// How far the mean joint velocities of moves a and b (b follows a; -1: at rest) differ,
/// as a multiple of what each joint's acceleration allows over the mean of their durations
/// (<= 1: within limits).
double accelerationExcess(const Arm& arm, const Moves& moves, int a, int b, double rate_a,
                          double rate_b) {
  const double duration_a = a >= 0 ? 1 / rate_a : 0, duration_b = b >= 0 ? 1 / rate_b : 0;
  const double mean_duration = (duration_a + duration_b) / 2;
  // A short move between long ones would meet the mean rule alone while the joint cannot
  // change its velocity within it: the shorter move bounds the change as well.
  const double shorter =
      a >= 0 && b >= 0 ? std::min(duration_a, duration_b) : std::max(duration_a, duration_b);
  double excess = 0;
  for (size_t j = 0; j < arm.joints.size(); ++j) {
    const double va = a >= 0 ? moves.delta_rad[a][j] * rate_a : 0;
    const double vb = b >= 0 ? moves.delta_rad[b][j] * rate_b : 0;
    const double limit = arm.joints[j].max_acceleration_rad_s2;
    excess = std::max({excess, std::abs(vb - va) / (limit * mean_duration),
                       std::abs(vb - va) / (2 * limit * shorter)});
  }
  return excess;
}

/// The joint steps of every move; rates are left for the caller to set.
Moves movesOf(const Arm& arm, const std::vector<Waypoint>& waypoints) {
  Moves moves;
  for (size_t i = 1; i < waypoints.size(); ++i) {
    std::vector<double> delta(arm.joints.size());
    for (size_t j = 0; j < delta.size(); ++j) {
      delta[j] = waypoints[i].q_rad[j] - waypoints[i - 1].q_rad[j];
    }
    moves.delta_rad.push_back(std::move(delta));
  }
  moves.rate.assign(moves.delta_rad.size(), 0);
  return moves;
}

// Tip speed along the path (mm/s): each move m runs the tip length_mm[m] with the joints at
// gradient[m] (rad per mm) times the speed.
struct PathSpeeds {
  std::vector<double> length_mm;
  std::vector<std::vector<double>> gradient;
  std::vector<double> top_speed;         // mm/s: the first joint to reach its velocity limit.
  std::vector<double> top_acceleration;  // mm/s^2: the first to reach its acceleration limit.
};

PathSpeeds pathSpeeds(const Arm& arm, const std::vector<Waypoint>& waypoints,
                      const TipSpeeds& tip) {
  PathSpeeds path;
  for (size_t i = 1; i < waypoints.size(); ++i) {
    const double length = std::max((waypoints[i].tip_mm - waypoints[i - 1].tip_mm).norm(), 1e-6);
    std::vector<double> gradient(arm.joints.size());
    const bool writing = waypoints[i].pen_down || waypoints[i - 1].pen_down;
    double speed = writing ? tip.write_mm_s : tip.travel_mm_s, acceleration = 1e9;
    for (size_t j = 0; j < gradient.size(); ++j) {
      gradient[j] = (waypoints[i].q_rad[j] - waypoints[i - 1].q_rad[j]) / length;
      if (std::abs(gradient[j]) > 0) {
        speed = std::min(speed, arm.joints[j].max_velocity_rad_s / std::abs(gradient[j]));
        acceleration =
            std::min(acceleration, arm.joints[j].max_acceleration_rad_s2 / std::abs(gradient[j]));
      }
    }
    path.length_mm.push_back(length);
    path.gradient.push_back(std::move(gradient));
    path.top_speed.push_back(speed);
    path.top_acceleration.push_back(acceleration);
  }
  return path;
}

/// Tip speed at every junction (0 at both ends): capped where the joint velocities change
/// direction (the change spread over the two moves' lengths at that speed may not exceed a
/// joint's acceleration), then reachable by accelerating forward and decelerating backward.
std::vector<double> junctionSpeeds(const Arm& arm, const PathSpeeds& path) {
  const size_t moves = path.length_mm.size();
  std::vector<double> speed(moves + 1, 0);
  for (size_t k = 1; k < moves; ++k) {
    double cap = std::min(path.top_speed[k - 1], path.top_speed[k]);
    for (size_t j = 0; j < arm.joints.size(); ++j) {
      const double turn = std::abs(path.gradient[k][j] - path.gradient[k - 1][j]);
      if (turn > 0) {
        cap = std::min(cap, std::sqrt(arm.joints[j].max_acceleration_rad_s2 *
                                      (path.length_mm[k - 1] + path.length_mm[k]) / (2 * turn)));
      }
    }
    speed[k] = cap;
  }
  for (size_t k = 1; k < moves; ++k) {
    speed[k] =
        std::min(speed[k], std::sqrt(speed[k - 1] * speed[k - 1] +
                                     2 * path.top_acceleration[k - 1] * path.length_mm[k - 1]));
  }
  for (size_t k = moves - 1; k >= 1; --k) {
    speed[k] = std::min(speed[k], std::sqrt(speed[k + 1] * speed[k + 1] +
                                            2 * path.top_acceleration[k] * path.length_mm[k]));
  }
  return speed;
}

/// Time to run `length` from speed `entry` to `exit` under `top` speed and `acceleration`.
double trapezoidDuration(double length, double entry, double exit, double top,
                         double acceleration) {
  const double peak = std::sqrt((2 * acceleration * length + entry * entry + exit * exit) / 2);
  if (peak <= top) return (2 * peak - entry - exit) / acceleration;
  const double ramps = (2 * top * top - entry * entry - exit * exit) / (2 * acceleration);
  return (2 * top - entry - exit) / acceleration + (length - ramps) / top;
}

/// Slows pairs of neighbouring moves until every joint's change of mean velocity between them
/// stays within its acceleration over their mean duration (the check preflight makes).
void settleAccelerations(const Arm& arm, Moves& moves) {
  const int count = static_cast<int>(moves.rate.size());
  for (int sweep = 0; sweep < 100; ++sweep) {
    bool settled = true;
    for (int m = 0; m <= count; ++m) {
      const int a = m - 1, b = m < count ? m : -1;
      const double rate_a = a >= 0 ? moves.rate[a] : 0, rate_b = b >= 0 ? moves.rate[b] : 0;
      const double excess = accelerationExcess(arm, moves, a, b, rate_a, rate_b);
      if (excess <= 1) continue;
      settled = false;
      // Slowing both by s divides the velocity change by s and multiplies the time by s.
      const double slow = std::sqrt(excess) * 1.001;
      if (a >= 0) moves.rate[a] /= slow;
      if (b >= 0) moves.rate[b] /= slow;
    }
    if (settled) return;
  }
}

std::string degrees(double value_rad, const Joint& joint) {
  // Rounded toward the inside of the range so that printing never leaves it.
  const double deg = value_rad / kDeg;
  double rounded = std::round(deg * 1000) / 1000;
  rounded = std::clamp(rounded, std::ceil(joint.min_rad / kDeg * 1000) / 1000,
                       std::floor(joint.max_rad / kDeg * 1000) / 1000);
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", rounded == 0 ? 0.0 : rounded);
  return text;
}

std::string motionLine(const Arm& arm, const std::vector<double>& q, double feed) {
  static const char* const kAxes[] = {"X", "Y", "Z", "A", "B", "C"};
  std::string line = "G1";
  for (size_t j = 0; j < q.size(); ++j)
    line += std::string(" ") + kAxes[j] + degrees(q[j], arm.joints[j]);
  char text[40];
  std::snprintf(text, sizeof text, " F%.3f", feed);
  return line + text;
}

}  // namespace

Preflight solveJoints(const Arm& arm, const Board& board, std::vector<Waypoint>& waypoints) {
  const Eigen::Vector3d approach = board.intoBoard();
  // The first point is solved near where the arm rests (its home pose), so that an arm with
  // joints to spare starts from the nearby solution rather than any one.
  std::vector<double> seed = arm.home_rad;
  std::vector<double> previous;
  for (size_t i = 0; i < waypoints.size(); ++i) {
    Waypoint& w = waypoints[i];
    w.tip_mm = board.pointAt(w.board_mm, w.height_mm);
    auto q = inverseKinematics(arm, w.tip_mm, approach, previous.empty() ? seed : previous);
    if (!q) return failure(waypoints, i, -1, "out of reach within the joint limits");
    if (!previous.empty()) {
      for (size_t j = 0; j < q->size(); ++j) {
        if (std::abs((*q)[j] - previous[j]) > kMaxJump_rad && w.pen_down) {
          return failure(waypoints, i, static_cast<int>(j),
                         "joint " + std::to_string(j + 1) + " would jump (the arm flips)");
        }
      }
    }
    w.q_rad = *q;
    previous = *q;
  }
  return {};
}

double timeParameterize(const Arm& arm, std::vector<Waypoint>& waypoints, const TipSpeeds& tip) {
  if (!(tip.write_mm_s > 0) || !(tip.travel_mm_s > 0)) {
    throw PlanError("tip speeds must be positive");
  }
  if (waypoints.empty()) return 0;
  waypoints.front().duration_s = 0;
  if (waypoints.size() == 1) return 0;
  Arm planning = arm;
  for (auto& joint : planning.joints) {
    joint.max_velocity_rad_s *= kPlanningShare;
    joint.max_acceleration_rad_s2 *= kPlanningShare;
  }
  // A joint's velocity changes both by speeding up along the path and by the path turning;
  // the profile gives each a share of the acceleration, so that together they stay within
  // it and the mean-velocity check below rarely has to slow moves (each slowing ripples).
  Arm along = planning, turning = planning;
  for (auto& joint : along.joints) joint.max_acceleration_rad_s2 *= kAlongShare;
  for (auto& joint : turning.joints) joint.max_acceleration_rad_s2 *= kTurnShare;
  const PathSpeeds path = pathSpeeds(along, waypoints, tip);
  const std::vector<double> junction = junctionSpeeds(turning, path);
  Moves moves = movesOf(planning, waypoints);
  for (size_t m = 0; m < moves.rate.size(); ++m) {
    const double duration = trapezoidDuration(path.length_mm[m], junction[m], junction[m + 1],
                                              path.top_speed[m], path.top_acceleration[m]);
    moves.rate[m] = 1 / std::max(duration, kMinMove_s);
  }
  settleAccelerations(planning, moves);
  double total_s = 0;
  waypoints.front().duration_s = 0;
  for (size_t m = 0; m < moves.rate.size(); ++m) {
    waypoints[m + 1].duration_s = 1 / moves.rate[m];
    total_s += waypoints[m + 1].duration_s;
  }
  return total_s;
}

double controllerDuration(const Arm& controller, const JointProgram& program) {
  const auto& w = program.waypoints;
  for (const auto& waypoint : w)
    if (waypoint.q_rad.size() > controller.joints.size())
      throw PlanError("the controller's limits cover fewer joints than the program moves");
  Arm limits = controller;
  limits.joints.resize(w.empty() ? 0 : w.front().q_rad.size());
  Moves moves = movesOf(limits, w);
  for (size_t m = 0; m < moves.rate.size(); ++m) {
    double duration = std::max(w[m + 1].duration_s, kMinMove_s);
    for (size_t j = 0; j < limits.joints.size(); ++j)
      duration =
          std::max(duration, std::abs(moves.delta_rad[m][j]) / limits.joints[j].max_velocity_rad_s);
    moves.rate[m] = 1 / duration;
  }
  settleAccelerations(limits, moves);
  double total_s = 0;
  for (double rate : moves.rate) total_s += 1 / rate;
  return total_s;
}

Preflight preflight(const Arm& arm, const Board& board, const JointProgram& program) {
  const auto& w = program.waypoints;
  for (size_t i = 0; i < w.size(); ++i) {
    if (w[i].q_rad.size() != arm.joints.size()) {
      return failure(w, i, -1, "no joint values (out of reach)");
    }
    if (const int j = jointBeyondLimits(arm, w[i].q_rad); j >= 0) {
      return failure(w, i, j, jointRange(arm, j, w[i].q_rad[j]));
    }
    const Eigen::Vector3d tip = forwardKinematics(arm, w[i].q_rad).translation();
    if ((tip - board.pointAt(w[i].board_mm, w[i].height_mm)).norm() > kTipTolerance_mm) {
      return failure(w, i, -1, "the joint values miss the point");
    }
  }
  Moves moves = movesOf(arm, w);
  for (size_t m = 0; m < moves.rate.size(); ++m) {
    const double duration = w[m + 1].duration_s;
    if (!(duration >= kMinMove_s * (1 - kLimitSlack))) {
      return failure(w, m + 1, -1, "a move is not timed");
    }
    moves.rate[m] = 1 / duration;
    for (size_t j = 0; j < arm.joints.size(); ++j) {
      if (std::abs(moves.delta_rad[m][j]) / duration >
          arm.joints[j].max_velocity_rad_s * (1 + kLimitSlack)) {
        return failure(w, m + 1, static_cast<int>(j),
                       "joint " + std::to_string(j + 1) + " would move faster than its limit");
      }
    }
  }
  Arm slack = arm;
  for (auto& joint : slack.joints) joint.max_acceleration_rad_s2 *= 1 + kLimitSlack;
  const int count = static_cast<int>(moves.rate.size());
  for (int m = 0; m <= count; ++m) {
    const int a = m - 1, b = m < count ? m : -1;
    if (accelerationExcess(slack, moves, a, b, a >= 0 ? moves.rate[a] : 0,
                           b >= 0 ? moves.rate[b] : 0) > 1) {
      return failure(w, static_cast<size_t>(m), -1, "a joint would accelerate beyond its limit");
    }
  }
  return {};
}

TipOnBoard tipOnBoard(const Arm& arm, const Board& board, const std::vector<double>& q_rad) {
  const Eigen::Vector3d offset = forwardKinematics(arm, q_rad).translation() - board.origin_mm;
  return {{offset.dot(board.right.normalized()), offset.dot(board.down.normalized())},
          -offset.dot(board.intoBoard())};
}

std::string rangeProblem(const Arm& arm, const std::vector<double>& q_rad) {
  if (q_rad.size() != arm.joints.size())
    return std::to_string(q_rad.size()) + " joint values for an arm of " +
           std::to_string(arm.joints.size()) + " joints";
  const int j = jointBeyondLimits(arm, q_rad);
  return j < 0 ? std::string() : jointRange(arm, j, q_rad[j]);
}

Preflight checkFirstMove(const Arm& arm, const JointProgram& program,
                         const std::vector<double>& from_rad) {
  Preflight result;
  result.ok = false;
  if (program.waypoints.empty()) {
    result.message = "the program is empty";
    return result;
  }
  if (from_rad.size() != arm.joints.size()) {
    result.message = "the arm's position is unknown (the controller reported " +
                     std::to_string(from_rad.size()) + " axes): its first move cannot be checked";
    return result;
  }
  if (const int j = jointBeyondLimits(arm, from_rad); j >= 0) {
    result.joint = j;
    result.message = "the arm is outside its ranges: " + jointRange(arm, j, from_rad[j]);
    return result;
  }
  const Board& board = program.board;
  const std::vector<double>& to = program.waypoints.front().q_rad;
  constexpr int kSteps = 200;
  for (int k = 0; k <= kSteps; ++k) {
    std::vector<double> q(from_rad.size());
    for (size_t j = 0; j < q.size(); ++j) q[j] = from_rad[j] + (to[j] - from_rad[j]) * k / kSteps;
    const TipOnBoard tip = tipOnBoard(arm, board, q);
    const double height_mm = tip.height_mm;
    if (height_mm < 1) {
      result.board_mm = tip.board_mm;
      char text[200];
      std::snprintf(text, sizeof text,
                    "the first move, from where the arm is, would bring the tip %.1f mm %s the "
                    "board at board (%.1f, %.1f) mm: move the arm clear of the board first",
                    std::abs(height_mm), height_mm < 0 ? "through" : "near", result.board_mm.x,
                    result.board_mm.y);
      result.message = text;
      return result;
    }
  }
  return {};
}

void quantizeJoints(const Arm& arm, std::vector<Waypoint>& waypoints) {
  for (auto& w : waypoints) {
    for (size_t j = 0; j < w.q_rad.size() && j < arm.joints.size(); ++j) {
      w.q_rad[j] = std::stod(degrees(w.q_rad[j], arm.joints[j])) * kDeg;
    }
  }
}

JobPlan planJob(const std::vector<CharacterInput>& characters, const style::Style& style,
                const Arm& arm, const PlanParams& params) {
  JobPlan plan;
  plan.strokes = boardStrokes(characters, style, arm.pen, params);
  if (plan.strokes.empty()) throw PlanError("nothing to write: no strokes");
  plan.program.arm_name = arm.name;
  plan.program.board = params.board;
  plan.program.waypoints = toolPath(plan.strokes, arm.pen, params);
  plan.preflight = solveJoints(arm, params.board, plan.program.waypoints);
  if (!plan.preflight.ok) return plan;
  quantizeJoints(arm, plan.program.waypoints);
  plan.program.duration_s = timeParameterize(arm, plan.program.waypoints, params.tip_speeds);
  double slowest_deg_s = std::numeric_limits<double>::infinity();
  for (const auto& joint : arm.joints) {
    slowest_deg_s = std::min(slowest_deg_s, joint.max_velocity_rad_s / kDeg);
  }
  plan.program.first_move_feed_deg_min = slowest_deg_s * 60 * params.first_move_velocity_ratio;
  plan.preflight = preflight(arm, params.board, plan.program);
  return plan;
}

std::vector<std::string> toGcode(const Arm& arm, const JointProgram& program) {
  if (program.waypoints.empty()) throw PlanError("the program is empty");
  if (arm.joints.size() > 6) throw PlanError("G-code carries at most 6 joints");
  for (size_t i = 0; i < program.waypoints.size(); ++i) {
    const auto& q = program.waypoints[i].q_rad;
    if (q.size() != arm.joints.size()) throw PlanError("waypoint without joint values");
    if (const int j = jointBeyondLimits(arm, q); j >= 0) {
      throw PlanError("refusing to write " + jointRange(arm, j, q[j]));
    }
    if (i > 0 && !(program.waypoints[i].duration_s > 0)) throw PlanError("untimed move");
  }
  if (!(program.first_move_feed_deg_min > 0) || !std::isfinite(program.first_move_feed_deg_min)) {
    throw PlanError("the first move has no feed rate");
  }
  if (const Preflight check = preflight(arm, program.board, program); !check.ok) {
    throw PlanError("refusing to write a job that fails preflight: " + check.message);
  }
  std::vector<std::string> lines = {"G21 G90 G94"};
  lines.push_back(
      motionLine(arm, program.waypoints.front().q_rad, program.first_move_feed_deg_min));
  lines.push_back("G93");
  int stroke = -1, character = -1;
  for (size_t i = 1; i < program.waypoints.size(); ++i) {
    const Waypoint& w = program.waypoints[i];
    if (w.stroke >= 0 && (w.stroke != stroke || w.character != character)) {
      lines.push_back(
          "; character " + std::to_string(w.character + 1) + " stroke " +
          std::to_string(w.stroke + 1) +
          (w.job_stroke >= 0 ? ", job stroke " + std::to_string(w.job_stroke + 1) : std::string()));
    }
    stroke = w.stroke;
    character = w.character;
    lines.push_back(motionLine(arm, w.q_rad, 60 / w.duration_s));
  }
  lines.push_back("G94");
  lines.push_back("M2");
  return lines;
}

}  // namespace shufa::control
