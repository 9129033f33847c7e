// Moves that start wherever the arm is: after a stop mid-stroke, a jog or a power-up. Each
// lifts the tip straight off the board first, then goes on lifted, and comes out as a
// JointProgram that is timed and passes preflight like any job (its first waypoint is the
// pose it starts from). Lengths in mm, angles in radians unless a name says _deg.
#pragma once

#include "control/plan.hpp"

#include <optional>
#include <string>
#include <vector>

namespace shufa::control {

/// The lowest the tip goes on the straight joint-space line from `from_rad` to `to_rad`
/// (what a controller runs for one G1 block), sampled finely enough for any arm's reach.
double lowestHeight(const Arm& arm, const Board& board, const std::vector<double>& from_rad,
                    const std::vector<double>& to_rad);

/// Lift and park: from `from_rad`, the tip straight up along the board's normal to the
/// travel height (pen.lift_mm + params.approach_mm) if it is lower, then one joint move to
/// `to_rad` (the arm's home when empty), which must keep the tip at least 1 mm off the
/// board. Throws PlanError naming the joint and limit, or the point, that makes it
/// impossible.
JointProgram parkProgram(const Arm& arm, const std::vector<double>& from_rad,
                         const PlanParams& params = {}, const std::vector<double>& to_rad = {});

/// The number of strokes a program writes (its distinct character-and-stroke pairs).
int strokeCount(const JointProgram& program);

/// Resume a job from stroke `from_stroke` (0-based over the whole job, in writing order):
/// from `from_rad`, lift straight off the board to the travel height, travel lifted to above
/// the start of that stroke, descend to the job's own approach of it, then the job as
/// planned from there to its end. Throws PlanError for a stroke the job lacks or a move
/// the arm cannot make.
JointProgram resumeProgram(const Arm& arm, const JointProgram& job,
                           const std::vector<double>& from_rad, int from_stroke,
                           const PlanParams& params = {});

/// Joint values for a jog from `from_rad`: the tip moved by (du, dv) on the board and dh
/// off it, the last link kept as it is where the arm allows. nullopt when out of reach.
std::optional<std::vector<double>> jogTarget(const Arm& arm, const Board& board,
                                             const std::vector<double>& from_rad,
                                             const cv::Point2d& delta_board_mm,
                                             double delta_height_mm);

/// What is wrong with a straight joint move from `from_rad` to `to_rad` (a jog, a declared
/// pose): a value beyond a joint's range (naming the joint and the range) or the tip going
/// deeper into the board than the pen may press (and deeper than it already is); empty
/// when nothing is.
std::string checkJointMove(const Arm& arm, const Board& board, const std::vector<double>& from_rad,
                           const std::vector<double>& to_rad);

}  // namespace shufa::control
