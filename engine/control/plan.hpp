// From classified strokes to a timed joint program (Section II-F): each stroke's style
// trajectory mapped onto where the stroke was found (Eq. 6-7, well defined for every
// direction), placed on the board in millimetres, lifted between strokes, pressed by its
// width, solved joint by joint, checked whole (preflight), timed under the arm's velocity
// and acceleration limits, and written as G-code (joints J1-J4 as axes X Y Z A, degrees).
#pragma once

#include "control/kinematics.hpp"
#include "style/style.hpp"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace shufa::control {

class PlanError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One stroke as the decomposition found it, in the input image's pixels.
struct StrokeInput {
  std::vector<cv::Point2d> skeleton_px;  ///< From where the brush starts to where it ends.
  std::vector<double> width_px;          ///< Per skeleton point; may be empty.
  std::string type;                      ///< Classified type: a cnchar name or a five-class name.
};

/// One character: its strokes in writing order and its ink box in the image.
struct CharacterInput {
  cv::Rect2d box_px;
  std::vector<StrokeInput> strokes;
};

/// The writing board in the arm's base frame. Board coordinates are millimetres from the
/// origin, u to the right and v down as a person facing the board reads it. The default is
/// the paper's setup: a board perpendicular to x0 at x0 = distance, facing the arm.
struct Board {
  Eigen::Vector3d origin_mm{920, 220, 150};  ///< Board point u = v = 0.
  Eigen::Vector3d right{0, -1, 0};           ///< Unit u axis.
  Eigen::Vector3d down{0, 0, -1};            ///< Unit v axis.
  /// Into the board, away from the arm (right x down).
  Eigen::Vector3d intoBoard() const { return right.cross(down).normalized(); }
  /// The base-frame point at board (u, v) and `height_mm` off the surface toward the arm
  /// (negative: pressed into it).
  Eigen::Vector3d pointAt(const cv::Point2d& board_mm, double height_mm) const;
};

/// Where characters go: square cells of `cell_mm`, in a row (or a column) from
/// `first_cell_mm`, each character's ink box fitted into its cell inside the margin.
struct Layout {
  cv::Point2d first_cell_mm{0, 0};  ///< Board (u, v) of the first cell's top-left corner.
  double cell_mm = 80;
  double gap_mm = 10;
  double margin_ratio = 0.1;  ///< Of the cell, on every side.
  bool column = false;        ///< Top to bottom instead of left to right.
};

/// The fastest the tip may move (the joints' limits may make it slower).
struct TipSpeeds {
  double write_mm_s = 100;   ///< While the pen touches the board: a brush needs time to ink.
  double travel_mm_s = 400;  ///< Lifted.
};

/// Board (u, v) of the top-left corner of character `index`'s cell.
cv::Point2d cellCorner(const Layout& layout, int index);

/// How a character's ink box (input pixels) is fitted into its cell: the box's longer side
/// spans the cell inside its margins, centre on centre.
struct CellMapping {
  cv::Point2d cell_centre_mm;
  cv::Point2d box_centre_px;
  double mm_per_px = 1;
  double character_mm = 1;  ///< One character unit (the box's longer side) on the board.
  cv::Point2d toBoard(const cv::Point2d& p) const {
    return cell_centre_mm + (p - box_centre_px) * mm_per_px;
  }
};
CellMapping cellMapping(const cv::Rect2d& box_px, int index, const Layout& layout);

/// How strokes are made, sampled and timed.
struct PlanParams {
  TipSpeeds tip_speeds;
  Board board;
  Layout layout;
  double gamma = 1, phi = 1;  ///< Eq. 6: style scale across (x) and down (y).
  /// Where each style stroke is pinned to its detected skeleton: 1 is the paper's Eq. 6-7
  /// (start and end only); K > 1 also pins the style stroke's points at arc-length fractions
  /// k/K to the skeleton's, Eq. 6-7 mapping each piece between (mapStyleStrokeAnchored).
  /// 4 keeps the style's shape within each quarter and the character's overall shape: chosen
  /// on ranks 1-3,500 in gkai00mp by ink IoU (docs/benchmarks.md).
  int style_anchors = 4;
  bool width_from_input = true;  ///< Pen width from the detected stroke, else the style's.
  double sample_mm = 1;          ///< Longest step along a written stroke.
  double travel_sample_mm = 5;   ///< Longest step while travelling lifted.
  double approach_mm = 40;       ///< The job starts and ends this far back from the lift height.
  /// The first move (from wherever the arm is to the job's start) runs at this share of the
  /// slowest joint's velocity limit, planned by the controller (G94).
  double first_move_velocity_ratio = 0.25;
};

/// A stroke on the board: points in board millimetres, the pen depth at each (mm, >= 0).
struct BoardStroke {
  int character = 0, stroke = 0;
  std::string type;
  std::vector<cv::Point2d> points_mm;
  std::vector<double> depth_mm;
  std::vector<double> width_mm;  ///< The line the pen writes at each point at its depth.
};

/// Eq. 6-7 for one stroke: the style's 15 points (character units, relative to the start)
/// mapped so that the stroke starts at `start` and ends at `end` (same units as both).
/// Along an axis where the style stroke moves enough (at least a quarter of its chord), the
/// deltas are scaled by the detected extent over their sum as printed; along an axis where
/// the sum is about zero (a vertical stroke in x), the deltas keep the chord's scale and the
/// remaining offset is spread along the stroke by arc length. gamma and phi then scale the
/// deltas across and down, as in the paper (1 keeps the end exact). A style stroke that
/// ends where it starts keeps its shape at `character_extent` (one character unit in the
/// units of start and end).
std::vector<cv::Point2d> mapStyleStroke(const std::vector<cv::Point2d>& style_points,
                                        const cv::Point2d& start, const cv::Point2d& end,
                                        double character_extent, double gamma = 1, double phi = 1);

/// Eq. 6-7 piece by piece: the style stroke and the detected skeleton (same units as the
/// result) are both cut at arc-length fractions k/anchors, and each style piece is mapped
/// onto its skeleton piece's start and end. anchors = 1 is mapStyleStroke onto the
/// skeleton's ends. The pieces' joins are kept once.
std::vector<cv::Point2d> mapStyleStrokeAnchored(const std::vector<cv::Point2d>& style_points,
                                                const std::vector<cv::Point2d>& skeleton,
                                                int anchors, double character_extent,
                                                double gamma = 1, double phi = 1);

/// The board strokes of every character, in writing order: each stroke's type looked up in
/// the style (style::strokeFor; a stroke without a type follows its own skeleton), mapped
/// onto its skeleton's start and end, laid out by
/// `params.layout`, with a depth from the width profile (input or style) through the arm's
/// pen curve, else the pen's fixed depth. Throws PlanError naming the character and stroke
/// whose type the style cannot write.
std::vector<BoardStroke> boardStrokes(const std::vector<CharacterInput>& characters,
                                      const style::Style& style, const Pen& pen,
                                      const PlanParams& params);

/// A point of the joint program: where the tip goes, the joint values that put it there,
/// and how long the move to it takes.
struct Waypoint {
  cv::Point2d board_mm;
  double height_mm = 0;  ///< Off the board toward the arm; negative while pressing.
  bool pen_down = false;
  int character = -1, stroke = -1;  ///< -1 while travelling.
  int job_stroke = -1;  ///< The stroke's place in the whole job, 0-based; -1 while travelling.
  Eigen::Vector3d tip_mm = Eigen::Vector3d::Zero();  ///< Base frame.
  std::vector<double> q_rad;
  double duration_s = 0;  ///< Of the move from the previous waypoint (0 for the first).
};

/// The result of checking a whole job before anything moves.
struct Preflight {
  bool ok = true;
  std::string message;   ///< Empty when ok; else what is wrong, with the point in board mm.
  int waypoint = -1;     ///< First offending waypoint.
  cv::Point2d board_mm;  ///< Where on the board.
  int character = -1, stroke = -1;
  int joint = -1;  ///< 0-based; -1 when the point is out of reach.
};

struct JointProgram {
  std::string arm_name;
  Board board;                         ///< Where the waypoints' board points are.
  std::vector<Waypoint> waypoints;     ///< The first is the approach point, reached by a G94 move.
  double first_move_feed_deg_min = 0;  ///< Feed of that first move (degrees per minute).
  double duration_s = 0;               ///< Sum of the planned moves after the first.
};

/// The tip path of the strokes: approach, then for each stroke travel lifted above its start,
/// press down to the first depth, write, lift; then back to the approach point. Sampled by
/// params.sample_mm / travel_sample_mm; no joint values yet.
std::vector<Waypoint> toolPath(const std::vector<BoardStroke>& strokes, const Pen& pen,
                               const PlanParams& params);

/// Joint values for every waypoint, each solution nearest the previous. Returns the
/// preflight of the solve: the first point out of reach or beyond a limit.
Preflight solveJoints(const Arm& arm, const Board& board, std::vector<Waypoint>& waypoints);

/// Sets each move's duration, the shortest under the tip speeds and 97% of every joint's velocity
/// limit
/// (|dq| / t <= v_max) and its acceleration limit between neighbouring moves (change of mean
/// velocity over the mean of their durations <= a_max), starting and ending at rest.
/// Returns the total.
double timeParameterize(const Arm& arm, std::vector<Waypoint>& waypoints,
                        const TipSpeeds& tip = {});

/// How long a controller whose per-joint limits are `controller`'s max_velocity_rad_s and
/// max_acceleration_rad_s2 (its other fields unused) takes for the moves after the first: no
/// move faster than planned nor than any joint's rate, then neighbouring moves slowed until
/// every joint's change of velocity between them stays within its acceleration (the rule
/// the plan was timed by). program.duration_s when the controller's limits are the arm's
/// or above; more when the controller will slow the job. Throws PlanError when `controller`
/// has fewer joints than the program.
double controllerDuration(const Arm& controller, const JointProgram& program);

/// Checks a solved, timed program whole: every value within its joint's range, every
/// move within the velocity and acceleration limits (the change of mean joint velocity
/// between neighbouring moves at most a_max times the mean of their durations and at most
/// 2 a_max times the shorter), every tip within 0.05 mm of where the waypoint says.
Preflight preflight(const Arm& arm, const Board& board, const JointProgram& program);

/// The whole plan: strokes -> tool path -> joints -> timing -> preflight.
struct JobPlan {
  std::vector<BoardStroke> strokes;
  JointProgram program;
  Preflight preflight;
};
JobPlan planJob(const std::vector<CharacterInput>& characters, const style::Style& style,
                const Arm& arm, const PlanParams& params = {});

/// Where the tip of joint values q is: board (u, v) and the height off the board toward the
/// arm (negative: pressed into it).
struct TipOnBoard {
  cv::Point2d board_mm;
  double height_mm = 0;
};
TipOnBoard tipOnBoard(const Arm& arm, const Board& board, const std::vector<double>& q_rad);

/// What is wrong with joint values against the arm's ranges: "joint 4 at 50.000 deg is outside
/// [-45.0, 45.0] deg" for the first value beyond its range, or a count other than the arm's
/// joints; empty when every value lies within its range.
std::string rangeProblem(const Arm& arm, const std::vector<double>& q_rad);

/// Checks the first move, from where the arm is (`from_rad`, as its controller reports it)
/// in a straight joint-space line to the program's first waypoint: a known position within
/// the ranges, and the tip at least 1 mm off the board all the way (the controller plans
/// this move itself, so it is checked before the job is sent).
Preflight checkFirstMove(const Arm& arm, const JointProgram& program,
                         const std::vector<double>& from_rad);

/// Joint values moved onto the 0.001 degree grid G-code prints, inside every range, so that
/// timing and preflight see exactly what is sent (planJob does this before timing).
void quantizeJoints(const Arm& arm, std::vector<Waypoint>& waypoints);

/// G-code for a program that passes preflight (run again here; throws PlanError otherwise,
/// and for any value beyond a limit): G21 G90, a G94 first move, then G93 inverse-time moves (F =
/// 60 / seconds) as G1 X Y Z A in degrees (3 decimals), G94 and M2 at the end. Comments (;) carry
/// the stroke being written.
std::vector<std::string> toGcode(const Arm& arm, const JointProgram& program);

}  // namespace shufa::control
