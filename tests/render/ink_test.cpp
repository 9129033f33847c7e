// The preview's timeline and ink: joints over time, the ink laid down by time t, and the
// flat paper view of what was written, laid over the input.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>

#include "render/render.hpp"
#include "style/style.hpp"

namespace shufa::render {
namespace {

using control::CharacterInput;
using control::StrokeInput;

const control::Arm& paperArm() {
  static const control::Arm arm =
      control::readArm(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json");
  return arm;
}

const style::Style& kaiMean() {
  static const style::Style style =
      style::readStyle(std::string(SHUFA_SOURCE_DIR) + "/assets/styles/kai-mean.json");
  return style;
}

StrokeInput line(cv::Point2d from, cv::Point2d to, const std::string& type, double width) {
  StrokeInput stroke;
  stroke.type = type;
  for (int i = 0; i <= 20; ++i) {
    stroke.skeleton_px.push_back(from + (to - from) * (i / 20.0));
    stroke.width_px.push_back(width);
  }
  return stroke;
}

/// One horizontal, 12 px wide, across a 160 px image: a 一.
CharacterInput one() {
  CharacterInput character;
  character.box_px = {20, 74, 120, 12};
  character.strokes = {line({26, 80}, {134, 80}, "", 12)};  // no type: its own skeleton
  return character;
}

control::JobPlan planned(const CharacterInput& character) {
  control::JobPlan plan = control::planJob({character}, kaiMean(), paperArm());
  EXPECT_TRUE(plan.preflight.ok) << plan.preflight.message;
  return plan;
}

TEST(RenderTimeline, WaypointTimesAddTheMovesAndJointsInterpolateLinearly) {
  const auto plan = planned(one());
  const auto& program = plan.program;
  const auto times = waypointTimes(program);
  ASSERT_EQ(times.size(), program.waypoints.size());
  EXPECT_EQ(times.front(), 0);
  EXPECT_NEAR(times.back(), program.duration_s, 1e-9);
  for (size_t i = 1; i < times.size(); ++i) EXPECT_GE(times[i], times[i - 1]);
  EXPECT_EQ(jointsAt(program, -1), program.waypoints.front().q_rad);
  EXPECT_EQ(jointsAt(program, program.duration_s + 5), program.waypoints.back().q_rad);
  // Halfway through move 10.
  const double t = (times[9] + times[10]) / 2;
  const auto q = jointsAt(program, t);
  for (size_t j = 0; j < q.size(); ++j) {
    EXPECT_NEAR(q[j], (program.waypoints[9].q_rad[j] + program.waypoints[10].q_rad[j]) / 2, 1e-12);
  }
}

TEST(RenderInk, GrowsAlongTheStrokeAndHasThePlannedWidth) {
  const auto plan = planned(one());
  const auto& program = plan.program;
  EXPECT_TRUE(inkUpTo(paperArm(), program, 0).empty());
  const auto all = inkUpTo(paperArm(), program, program.duration_s);
  ASSERT_EQ(all.size(), 1u);
  const auto& written = all.front();
  ASSERT_EQ(plan.strokes.size(), 1u);
  const auto& stroke = plan.strokes.front();
  // It runs from the planned stroke's start to its end.
  EXPECT_LT(cv::norm(written.points_mm.front() - stroke.points_mm.front()), 0.5);
  EXPECT_LT(cv::norm(written.points_mm.back() - stroke.points_mm.back()), 0.5);
  // 12 px of a 120 px box in a 64 mm character (80 mm cell less 10% margins): 6.4 mm, the
  // width the depth was chosen for, read back through the pen curve. The ends taper in.
  const double middle = written.width_mm[written.width_mm.size() / 2];
  EXPECT_NEAR(middle, 6.4, 0.3);
  // Halfway in time, part of the stroke is written: it ends between the stroke's ends.
  const auto times = waypointTimes(program);
  size_t first_down = 0;
  while (first_down < program.waypoints.size() &&
         !(program.waypoints[first_down].pen_down && program.waypoints[first_down].height_mm <= 0))
    ++first_down;
  size_t last_down = first_down;
  while (last_down + 1 < program.waypoints.size() && program.waypoints[last_down + 1].pen_down &&
         program.waypoints[last_down + 1].height_mm <= 0)
    ++last_down;
  const double mid_t = (times[first_down] + times[last_down]) / 2;
  const auto part = inkUpTo(paperArm(), program, mid_t);
  ASSERT_EQ(part.size(), 1u);
  const double end_u = part.front().points_mm.back().x;
  EXPECT_GT(end_u, stroke.points_mm.front().x + 5);
  EXPECT_LT(end_u, stroke.points_mm.back().x - 5);
}

TEST(RenderInk, PaperViewLiesOverTheInput) {
  const CharacterInput character = one();
  const auto plan = planned(character);
  const auto ink = inkUpTo(paperArm(), plan.program, plan.program.duration_s);
  const cv::Mat paper = paperView(ink, {character.box_px}, {}, {160, 160});
  ASSERT_EQ(paper.size(), cv::Size(160, 160));
  ASSERT_EQ(paper.type(), CV_8U);
  // The input's band (y 74..86, x 26..134) is ink in the middle; above and below it is paper.
  EXPECT_LT(paper.at<uchar>(80, 80), 64);
  EXPECT_LT(paper.at<uchar>(80, 40), 64);
  EXPECT_EQ(paper.at<uchar>(66, 80), 255);
  EXPECT_EQ(paper.at<uchar>(94, 80), 255);
  EXPECT_EQ(paper.at<uchar>(80, 10), 255);
  EXPECT_EQ(paper.at<uchar>(80, 150), 255);
  // The band's thickness is the input's 12 px, give or take the ends' anti-aliasing.
  int dark = 0;
  for (int y = 0; y < 160; ++y) dark += paper.at<uchar>(y, 80) < 128;
  EXPECT_NEAR(dark, 12, 2);
}

TEST(RenderInk, DrawInkRefusesOtherImageTypes) {
  cv::Mat colour(10, 10, CV_8UC3);
  EXPECT_THROW(drawInk(colour, {}, {}), RenderError);
  EXPECT_THROW(paperView({}, {}, {}, {0, 0}), RenderError);
}

TEST(RenderGcode, ReadsBackTheProgramItWasWrittenFrom) {
  const CharacterInput character = one();
  const auto plan = planned(character);
  const auto lines = control::toGcode(paperArm(), plan.program);
  const auto program = programFromGcode(lines, paperArm());
  const auto& a = plan.program.waypoints;
  const auto& b = program.waypoints;
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < a[i].q_rad.size(); ++j)
      ASSERT_NEAR(b[i].q_rad[j], a[i].q_rad[j], 0.0006 * std::numbers::pi / 180) << i;
    if (i > 0) {
      ASSERT_NEAR(b[i].duration_s, a[i].duration_s, 1e-3 * a[i].duration_s + 1e-6) << i;
    }
    EXPECT_EQ(b[i].pen_down, a[i].pen_down) << i << " at height " << a[i].height_mm;
    EXPECT_LT(cv::norm(b[i].board_mm - a[i].board_mm), 0.05) << i;
  }
  EXPECT_NEAR(program.duration_s, plan.program.duration_s, 1e-3 * plan.program.duration_s);
  // The same ink, so the same paper view.
  const cv::Mat from_plan =
      paperView(inkUpTo(paperArm(), plan.program, 1e9), {character.box_px}, {}, {160, 160});
  const cv::Mat from_gcode =
      paperView(inkUpTo(paperArm(), program, 1e9), {character.box_px}, {}, {160, 160});
  const double both = cv::countNonZero((from_plan < 128) & (from_gcode < 128));
  const double either = cv::countNonZero((from_plan < 128) | (from_gcode < 128));
  EXPECT_GT(both / either, 0.98);
}

TEST(RenderGcode, RefusesWhatItCannotRunNamingTheLine) {
  const auto& arm = paperArm();
  const auto refused = [&](const std::vector<std::string>& lines, const std::string& part) {
    try {
      programFromGcode(lines, arm);
      ADD_FAILURE() << "accepted: " << lines.back();
    } catch (const RenderError& error) {
      EXPECT_NE(std::string(error.what()).find(part), std::string::npos) << error.what();
    }
  };
  const std::string first = "G1 X0 Y-60 Z90 A-30 F600";
  refused({"G21 G90 G94", "G1 X0 Y-60 Z90 F600"}, "line 2: the first move must give every axis");
  refused({"G21 G90 G94", first, "G1 X1 F600"}, "line 3: moves after the first must be G93");
  refused({"G21 G90 G94", first, "G93", "G1 X1"}, "line 4: a G93 move needs F > 0");
  refused({"G21 G90 G94", first, "G93", "G1 X1 B5 F10"}, "line 4: axis for a joint");
  refused({"G21 G90 G94", "G28"}, "line 2: unsupported G28");
  refused({"G21 G90 G94", "G0 X0 Y-60 Z90 A-30"}, "line 2: unsupported G0");
  refused({"G21 G90 G94", first, "G93", "G1 X1 F0.001"}, "line 4: a move longer than an hour");
  refused({"G21 G90 G94", "S1000"}, "line 2: unsupported word");
  refused({"G21 G90 G94", "G1 Xabc"}, "line 2: cannot read");
  refused({"G21"}, "no moves");
}

}  // namespace
}  // namespace shufa::render
