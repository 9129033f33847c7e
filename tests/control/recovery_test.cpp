// Moves from wherever the arm is: park, resume from a stroke, jog checks, and the job's time
// under a controller's own limits, on the paper's arm writing a 十.
#include "control/recovery.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

const Arm& paperArm() {
  static const Arm arm = readArm(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json");
  return arm;
}

StrokeInput line(cv::Point2d from, cv::Point2d to, const std::string& type) {
  StrokeInput stroke;
  stroke.type = type;
  for (int i = 0; i <= 20; ++i) {
    stroke.skeleton_px.push_back(from + (to - from) * (i / 20.0));
    stroke.width_px.push_back(12);
  }
  return stroke;
}

/// A planned 十: a horizontal, then a vertical.
const JobPlan& crossJob() {
  static const JobPlan plan = [] {
    CharacterInput character;
    character.box_px = {20, 20, 120, 120};
    character.strokes = {line({20, 80}, {140, 80}, "横"), line({80, 20}, {80, 140}, "竖")};
    const style::Style style =
        style::readStyle(std::string(SHUFA_SOURCE_DIR) + "/assets/styles/kai-mean.json");
    return planJob({character}, style, paperArm());
  }();
  return plan;
}

/// The first waypoint of the job with the pen pressed into the board: a stop mid-stroke.
const Waypoint& midStroke() {
  for (const auto& w : crossJob().program.waypoints)
    if (w.pen_down && w.height_mm < -0.5) return w;
  throw std::runtime_error("the job never presses");
}

TEST(ControlRecovery, ParkLiftsStraightUpThenGoesHomeClearOfTheBoard) {
  ASSERT_TRUE(crossJob().preflight.ok) << crossJob().preflight.message;
  const Arm& arm = paperArm();
  const PlanParams params;
  const Waypoint& stop = midStroke();
  const JointProgram park = parkProgram(arm, stop.q_rad, params);
  ASSERT_GE(park.waypoints.size(), 3u);
  EXPECT_EQ(park.waypoints.front().q_rad.size(), 4u);
  for (size_t j = 0; j < 4; ++j) EXPECT_NEAR(park.waypoints.front().q_rad[j], stop.q_rad[j], 1e-4);
  // Up along the normal: the board point stays, the height rises, to the travel height.
  size_t k = 1;
  for (; k < park.waypoints.size() && park.waypoints[k].height_mm < arm.pen.lift_mm; ++k) {
    EXPECT_GT(park.waypoints[k].height_mm, park.waypoints[k - 1].height_mm);
    EXPECT_LT(cv::norm(park.waypoints[k].board_mm - stop.board_mm), 0.05);
  }
  const Waypoint& home = park.waypoints.back();
  for (size_t j = 0; j < 4; ++j) EXPECT_NEAR(home.q_rad[j], arm.home_rad[j], 1e-4);
  EXPECT_GE(
      lowestHeight(arm, params.board, park.waypoints[park.waypoints.size() - 2].q_rad, home.q_rad),
      1.0);
  EXPECT_TRUE(preflight(arm, params.board, park).ok);
  EXPECT_GT(park.duration_s, 0);
}

TEST(ControlRecovery, ParkRefusesAWayHomeThroughTheBoardAndAPoseOutsideTheRanges) {
  const Arm& arm = paperArm();
  // Straight out (all joints 0) the tip lies 134 mm beyond the board plane.
  EXPECT_THROW(parkProgram(arm, arm.home_rad, {}, std::vector<double>(4, 0.0)), PlanError);
  std::vector<double> beyond = arm.home_rad;
  beyond[3] = 50 * kDeg;
  try {
    parkProgram(arm, beyond);
    FAIL() << "parked from outside the ranges";
  } catch (const PlanError& error) {
    EXPECT_NE(std::string(error.what()).find("joint 4"), std::string::npos) << error.what();
  }
}

TEST(ControlRecovery, ResumeLiftsTravelsDescendsThenRunsTheJobFromThatStroke) {
  const JobPlan& job = crossJob();
  const Arm& arm = paperArm();
  const PlanParams params;
  ASSERT_EQ(strokeCount(job.program), 2);
  const JointProgram resumed = resumeProgram(arm, job.program, midStroke().q_rad, 1, params);
  // The tail is the job's own, from the top of its descent onto the second stroke.
  const auto& w = job.program.waypoints;
  size_t first = 0;
  while (w[first].job_stroke != 1) ++first;
  size_t entry = first;
  while (w[entry - 1].height_mm > w[entry].height_mm) --entry;
  const size_t tail = w.size() - entry;
  ASSERT_GT(resumed.waypoints.size(), tail);
  for (size_t i = 0; i < tail; ++i) {
    const auto& a = resumed.waypoints[resumed.waypoints.size() - tail + i].q_rad;
    for (size_t j = 0; j < 4; ++j) ASSERT_NEAR(a[j], w[entry + i].q_rad[j], 1e-9) << i;
  }
  // Before it: never a stroke of the first, and up at the travel height on the way.
  double highest = -1e9;
  for (size_t i = 0; i + tail < resumed.waypoints.size(); ++i) {
    EXPECT_NE(resumed.waypoints[i].job_stroke, 0);
    highest = std::max(highest, resumed.waypoints[i].height_mm);
  }
  EXPECT_NEAR(highest, arm.pen.lift_mm + params.approach_mm,
              0.05);  // joints on the 0.001 degree grid
  EXPECT_TRUE(preflight(arm, params.board, resumed).ok);
  EXPECT_THROW(resumeProgram(arm, job.program, midStroke().q_rad, 2, params), PlanError);
}

TEST(ControlRecovery, JointMovesIntoTheBoardOrPastARangeAreNamed) {
  const Arm& arm = paperArm();
  const Board board;
  std::vector<double> past = arm.home_rad;
  past[3] = 46 * kDeg;
  const std::string range = checkJointMove(arm, board, arm.home_rad, past);
  EXPECT_NE(range.find("joint 4"), std::string::npos) << range;
  EXPECT_NE(range.find("45.0"), std::string::npos) << range;
  const auto deep = jogTarget(arm, board, arm.home_rad, {0, 0},
                              -tipOnBoard(arm, board, arm.home_rad).height_mm - 20);
  ASSERT_TRUE(deep);
  EXPECT_NE(checkJointMove(arm, board, arm.home_rad, *deep).find("into the board"),
            std::string::npos);
  // Lifting out of the board from a pose already too deep is allowed: it only gets better.
  EXPECT_EQ(checkJointMove(arm, board, *deep, arm.home_rad), "");
  const auto aside = jogTarget(arm, board, arm.home_rad, {10, 0}, 0);
  ASSERT_TRUE(aside);
  const TipOnBoard before = tipOnBoard(arm, board, arm.home_rad),
                   after = tipOnBoard(arm, board, *aside);
  EXPECT_NEAR(after.board_mm.x - before.board_mm.x, 10, 1e-6);
  EXPECT_NEAR(after.board_mm.y, before.board_mm.y, 1e-6);
  EXPECT_NEAR(after.height_mm, before.height_mm, 1e-6);
}

TEST(ControlRecovery, ControllerDurationIsThePlanUnderTheArmsLimitsAndLongerUnderLowerOnes) {
  const JointProgram& program = crossJob().program;
  const Arm& arm = paperArm();
  EXPECT_NEAR(controllerDuration(arm, program), program.duration_s, 0.005 * program.duration_s);
  // Velocities x s and accelerations x s^2 scale every admissible timing by 1/s.
  const double s = 0.5;
  Arm slower = arm;
  for (auto& joint : slower.joints) {
    joint.max_velocity_rad_s *= s;
    joint.max_acceleration_rad_s2 *= s * s;
  }
  EXPECT_GE(controllerDuration(slower, program), 0.99 * program.duration_s / s);
  Arm faster = arm;
  for (auto& joint : faster.joints) joint.max_velocity_rad_s *= 10;
  EXPECT_NEAR(controllerDuration(faster, program), program.duration_s, 0.005 * program.duration_s);
}

}  // namespace
}  // namespace shufa::control
