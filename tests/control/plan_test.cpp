// Trajectories, placement, timing, preflight and G-code on the paper's arm.
#include "control/plan.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

const Arm& paperArm() {
  static const Arm arm = readArm(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json");
  return arm;
}

const style::Style& kaiMean() {
  static const style::Style style =
      style::readStyle(std::string(SHUFA_SOURCE_DIR) + "/assets/styles/kai-mean.json");
  return style;
}

StrokeInput line(cv::Point2d from, cv::Point2d to, const std::string& type, double width = 0) {
  StrokeInput stroke;
  stroke.type = type;
  for (int i = 0; i <= 20; ++i) {
    stroke.skeleton_px.push_back(from + (to - from) * (i / 20.0));
    if (width > 0) stroke.width_px.push_back(width);
  }
  return stroke;
}

/// A 160 px character: a horizontal over a vertical (a 十).
CharacterInput cross() {
  CharacterInput character;
  character.box_px = {20, 20, 120, 120};
  character.strokes = {line({20, 80}, {140, 80}, "横", 12), line({80, 20}, {80, 140}, "竖", 12)};
  return character;
}

TEST(ControlTrajectory, HorizontalPrimitiveKeepsTheDetectedStartAndEnd) {
  const auto horizontal = style::strokeFor(kaiMean(), "横");
  ASSERT_TRUE(horizontal.has_value());
  const cv::Point2d start(10, 40), end(70, 37);
  const auto mapped = mapStyleStroke(horizontal->points, start, end, 80);
  ASSERT_EQ(mapped.size(), 15u);
  EXPECT_LT(cv::norm(mapped.front() - start), 1e-9);
  EXPECT_LT(cv::norm(mapped.back() - end), 1e-9);
  // x advances monotonically along a horizontal, as the primitive does.
  for (size_t i = 1; i < mapped.size(); ++i) EXPECT_GT(mapped[i].x, mapped[i - 1].x);
}

TEST(ControlTrajectory, VerticalStrokeIsWellDefinedWhereEq6DividesByZero) {
  // Sum of x deltas exactly zero: the printed Eq. 6 divides by it.
  std::vector<cv::Point2d> vertical;
  for (int i = 0; i < 15; ++i) vertical.push_back({0.01 * std::sin(i * 0.45), i / 14.0 * 0.6});
  vertical.back().x = 0;
  const cv::Point2d start(40, 10), end(42, 70);
  const auto mapped = mapStyleStroke(vertical, start, end, 80);
  for (const auto& p : mapped) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y));
  EXPECT_LT(cv::norm(mapped.front() - start), 1e-9);
  EXPECT_LT(cv::norm(mapped.back() - end), 1e-9);
  // The wobble keeps the chord's scale (60 / 0.6 = 100 mm per unit): 1 unit of x wobble.
  double wobble = 0;
  for (size_t i = 0; i < mapped.size(); ++i) {
    const double straight = start.x + (end.x - start.x) * (mapped[i].y - start.y) / 60;
    wobble = std::max(wobble, std::abs(mapped[i].x - straight));
  }
  EXPECT_GT(wobble, 0.5);
  EXPECT_LT(wobble, 1.5);
}

TEST(ControlTrajectory, AnchoredMappingPinsTheStyleToTheSkeletonAtItsQuarters) {
  const auto style_stroke = style::strokeFor(kaiMean(), "横折");
  ASSERT_TRUE(style_stroke.has_value());
  // An L: right 60 mm, then down 40 mm (board units).
  std::vector<cv::Point2d> skeleton;
  for (int i = 0; i <= 60; ++i) skeleton.emplace_back(10 + i, 20);
  for (int i = 1; i <= 40; ++i) skeleton.emplace_back(70, 20 + i);
  const auto paper = mapStyleStroke(style_stroke->points, skeleton.front(), skeleton.back(), 64);
  EXPECT_EQ(mapStyleStrokeAnchored(style_stroke->points, skeleton, 1, 64), paper);
  const auto anchored = mapStyleStrokeAnchored(style_stroke->points, skeleton, 4, 64);
  EXPECT_LT(cv::norm(anchored.front() - skeleton.front()), 1e-9);
  EXPECT_LT(cv::norm(anchored.back() - skeleton.back()), 1e-9);
  // The skeleton's quarter points (25, 50, 75 mm along its 100) are on the mapped stroke.
  for (const cv::Point2d& quarter :
       {cv::Point2d(35, 20), cv::Point2d(60, 20), cv::Point2d(70, 35)}) {
    double nearest = 1e9;
    for (const auto& p : anchored) nearest = std::min(nearest, cv::norm(p - quarter));
    EXPECT_LT(nearest, 1e-6) << quarter;
  }
  // The paper's mapping, pinned at the ends only, misses some of them.
  double paper_worst = 0;
  for (const cv::Point2d& quarter :
       {cv::Point2d(35, 20), cv::Point2d(60, 20), cv::Point2d(70, 35)}) {
    double nearest = 1e9;
    for (const auto& p : paper) nearest = std::min(nearest, cv::norm(p - quarter));
    paper_worst = std::max(paper_worst, nearest);
  }
  EXPECT_GT(paper_worst, 0.5);
  EXPECT_THROW(mapStyleStrokeAnchored(style_stroke->points, skeleton, 0, 64), PlanError);
  EXPECT_THROW(mapStyleStrokeAnchored(style_stroke->points, {}, 4, 64), PlanError);
}

TEST(ControlTrajectory, GammaAndPhiScaleTheStrokeAsInThePaper) {
  const auto stroke = style::strokeFor(kaiMean(), "捺");
  ASSERT_TRUE(stroke.has_value());
  const cv::Point2d start(0, 0), end(50, 40);
  const auto plain = mapStyleStroke(stroke->points, start, end, 80);
  const auto wide = mapStyleStroke(stroke->points, start, end, 80, 1.5, 1);
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_NEAR(wide[i].x - start.x, 1.5 * (plain[i].x - start.x), 1e-9);
    EXPECT_NEAR(wide[i].y, plain[i].y, 1e-9);
  }
}

TEST(ControlTrajectory, CharactersAreLaidOutInCellsOfTheirSize) {
  PlanParams params;
  params.layout.cell_mm = 100;
  params.layout.gap_mm = 20;
  params.layout.margin_ratio = 0.1;
  const auto strokes = boardStrokes({cross(), cross()}, kaiMean(), paperArm().pen, params);
  ASSERT_EQ(strokes.size(), 4u);
  // The 120 px box fills 80 mm of the 100 mm cell: the horizontal runs from 10 to 90 mm.
  EXPECT_NEAR(strokes[0].points_mm.front().x, 10, 1e-9);
  EXPECT_NEAR(strokes[0].points_mm.back().x, 90, 1e-9);
  EXPECT_NEAR(strokes[0].points_mm.front().y, 50, 1e-9);
  // The second character sits one cell and one gap to the right.
  EXPECT_NEAR(strokes[2].points_mm.front().x - strokes[0].points_mm.front().x, 120, 1e-9);
  params.layout.column = true;
  const auto column = boardStrokes({cross(), cross()}, kaiMean(), paperArm().pen, params);
  EXPECT_NEAR(column[2].points_mm.front().y - column[0].points_mm.front().y, 120, 1e-9);
  EXPECT_NEAR(column[2].points_mm.front().x, column[0].points_mm.front().x, 1e-9);
}

TEST(ControlTrajectory, PenDepthFollowsTheWidth) {
  CharacterInput character = cross();
  character.strokes[1] = line({80, 20}, {80, 140}, "竖", 24);  // twice as wide
  PlanParams params;
  const auto strokes = boardStrokes({character}, kaiMean(), paperArm().pen, params);
  const double mm_per_px = 80 * 0.8 / 120;
  EXPECT_NEAR(strokes[0].depth_mm[5], depthForWidth(paperArm().pen, 12 * mm_per_px), 1e-9);
  EXPECT_GT(strokes[1].depth_mm[5], strokes[0].depth_mm[5]);
  // The written width comes back from the depth: the detected one, 6.4 mm, within the curve.
  ASSERT_EQ(strokes[0].width_mm.size(), strokes[0].points_mm.size());
  EXPECT_NEAR(strokes[0].width_mm[5], 12 * mm_per_px, 1e-9);
  // Without a width profile the style's width is used; without either, the fixed depth.
  character.strokes[0].width_px.clear();
  const auto styled = boardStrokes({character}, kaiMean(), paperArm().pen, params);
  EXPECT_GT(styled[0].depth_mm[5], 0);
  style::Style bare = kaiMean();
  for (auto& [type, stroke] : bare.strokes) stroke.width.clear();
  const auto fixed = boardStrokes({character}, bare, paperArm().pen, params);
  for (double depth : fixed[0].depth_mm) EXPECT_DOUBLE_EQ(depth, paperArm().pen.depth_mm);
}

TEST(ControlTrajectory, AbsurdScalesAreRefusedBeforeSampling) {
  PlanParams params;
  params.gamma = 1e6;  // a stroke a kilometre wide
  EXPECT_THROW(planJob({cross()}, kaiMean(), paperArm(), params), PlanError);
  params.gamma = 1;
  params.layout.cell_mm = 1e7;
  EXPECT_THROW(planJob({cross()}, kaiMean(), paperArm(), params), PlanError);
}

TEST(ControlTrajectory, UnknownTypeNamesTheStroke) {
  CharacterInput character = cross();
  character.strokes[1].type = "no-such-type";
  try {
    boardStrokes({character}, kaiMean(), paperArm().pen, {});
    ADD_FAILURE() << "accepted an unknown type";
  } catch (const PlanError& error) {
    EXPECT_NE(std::string(error.what()).find("character 1 stroke 2"), std::string::npos)
        << error.what();
  }
}

TEST(ControlTrajectory, ToolPathLiftsBetweenStrokesAndPressesOnlyWhileWriting) {
  PlanParams params;
  const auto strokes = boardStrokes({cross()}, kaiMean(), paperArm().pen, params);
  const auto path = toolPath(strokes, paperArm().pen, params);
  ASSERT_GT(path.size(), 100u);
  EXPECT_GT(path.front().height_mm, paperArm().pen.lift_mm);
  EXPECT_GT(path.back().height_mm, paperArm().pen.lift_mm);
  int pen_downs = 0;
  for (size_t i = 1; i < path.size(); ++i) {
    if (path[i].pen_down && !path[i - 1].pen_down) ++pen_downs;
    if (path[i].stroke < 0) {
      EXPECT_GE(path[i].height_mm, paperArm().pen.lift_mm - 1e-9);
    }
    const double step = std::hypot(cv::norm(path[i].board_mm - path[i - 1].board_mm),
                                   path[i].height_mm - path[i - 1].height_mm);
    EXPECT_LE(step, params.travel_sample_mm + 1e-9);
    if (path[i].pen_down && path[i - 1].pen_down) {
      EXPECT_LE(step, params.sample_mm * 1.01);
    }
  }
  EXPECT_EQ(pen_downs, 2);  // one continuous pen-down motion per stroke
}

TEST(ControlPlan, BoardRoundTripsThroughInverseAndForward) {
  // The whole default board area (five 80 mm cells in a row, pressed and lifted) is reachable
  // and every solution lands on its point.
  const Board board;
  int points = 0;
  for (double u = 0; u <= 440; u += 4) {
    for (double v = 0; v <= 80; v += 4) {
      for (double height : {-8.0, 0.0, 55.0}) {
        const Eigen::Vector3d tip = board.pointAt({u, v}, height);
        const auto q = inverseKinematics(paperArm(), tip, board.intoBoard());
        ASSERT_TRUE(q.has_value()) << u << " " << v << " " << height;
        ASSERT_LT((forwardKinematics(paperArm(), *q).translation() - tip).norm(), 1e-6);
        ++points;
      }
    }
  }
  EXPECT_GT(points, 6000);
}

TEST(ControlPlan, PlanPassesPreflightAndRespectsEveryLimit) {
  const JobPlan plan = planJob({cross()}, kaiMean(), paperArm());
  ASSERT_TRUE(plan.preflight.ok) << plan.preflight.message;
  const auto& w = plan.program.waypoints;
  double fastest_ratio = 0, total_s = 0;
  for (size_t i = 1; i < w.size(); ++i) {
    ASSERT_TRUE(withinLimits(paperArm(), w[i].q_rad));
    total_s += w[i].duration_s;
    for (size_t j = 0; j < 4; ++j) {
      const double v = std::abs(w[i].q_rad[j] - w[i - 1].q_rad[j]) / w[i].duration_s;
      EXPECT_LE(v, paperArm().joints[j].max_velocity_rad_s * (1 + 1e-9));
      fastest_ratio = std::max(fastest_ratio, v / paperArm().joints[j].max_velocity_rad_s);
      if (i + 1 < w.size()) {
        const double next = (w[i + 1].q_rad[j] - w[i].q_rad[j]) / w[i + 1].duration_s;
        const double here = (w[i].q_rad[j] - w[i - 1].q_rad[j]) / w[i].duration_s;
        EXPECT_LE(std::abs(next - here) / ((w[i].duration_s + w[i + 1].duration_s) / 2),
                  paperArm().joints[j].max_acceleration_rad_s2 * (1 + 1e-9));
      }
    }
  }
  EXPECT_NEAR(plan.program.duration_s, total_s, 1e-9);
  // Timed to the limits, not far below them: somewhere a joint runs near its top speed.
  EXPECT_GT(fastest_ratio, 0.5);
  EXPECT_GT(plan.program.duration_s, 1);
}

TEST(ControlPlan, PreflightReportsTheFirstPointOutOfReachInBoardMillimetres) {
  PlanParams params;
  params.layout.first_cell_mm = {0, 0};
  params.layout.cell_mm = 1000;  // strokes far out of the reachable disc
  const JobPlan plan = planJob({cross()}, kaiMean(), paperArm(), params);
  ASSERT_FALSE(plan.preflight.ok);
  ASSERT_GE(plan.preflight.waypoint, 0);
  const Waypoint& bad = plan.program.waypoints[plan.preflight.waypoint];
  EXPECT_EQ(plan.preflight.board_mm, bad.board_mm);
  EXPECT_FALSE(inverseKinematics(paperArm(), params.board.pointAt(bad.board_mm, bad.height_mm),
                                 params.board.intoBoard())
                   .has_value());
  // Every earlier point was reachable: it is the first.
  for (int i = 0; i < plan.preflight.waypoint; ++i) {
    const Waypoint& w = plan.program.waypoints[i];
    EXPECT_TRUE(inverseKinematics(paperArm(), params.board.pointAt(w.board_mm, w.height_mm),
                                  params.board.intoBoard())
                    .has_value());
  }
  EXPECT_NE(plan.preflight.message.find("mm"), std::string::npos) << plan.preflight.message;
  EXPECT_THROW(toGcode(paperArm(), plan.program), PlanError);
}

TEST(ControlPlan, PreflightCatchesValuesBeyondLimitsAndTooFastMoves) {
  JobPlan plan = planJob({cross()}, kaiMean(), paperArm());
  ASSERT_TRUE(plan.preflight.ok);
  JointProgram tampered = plan.program;
  tampered.waypoints[10].q_rad[3] = 50 * kDeg;  // beyond joint 4's 45 deg
  Preflight result = preflight(paperArm(), Board{}, tampered);
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.waypoint, 10);
  EXPECT_EQ(result.joint, 3);
  EXPECT_THROW(toGcode(paperArm(), tampered), PlanError);
  tampered = plan.program;
  for (auto& w : tampered.waypoints) w.duration_s /= 3;
  EXPECT_FALSE(preflight(paperArm(), Board{}, tampered).ok);
}

TEST(ControlPlan, PreflightCatchesAShortMoveBetweenLongOnes) {
  JobPlan plan = planJob({cross()}, kaiMean(), paperArm());
  ASSERT_TRUE(plan.preflight.ok);
  auto& w = plan.program.waypoints;
  // The fastest duration the velocity limits allow for one move in the middle of a stroke,
  // with its neighbours slowed right down: velocity-legal, acceleration-impossible.
  size_t m = 0;
  for (size_t i = 2; i + 2 < w.size() && !m; ++i) {
    if (w[i].pen_down && w[i - 1].pen_down && w[i + 1].pen_down) m = i;
  }
  ASSERT_GT(m, 0u);
  double fastest = 0;
  for (size_t j = 0; j < 4; ++j) {
    fastest = std::max(fastest, std::abs(w[m].q_rad[j] - w[m - 1].q_rad[j]) /
                                    paperArm().joints[j].max_velocity_rad_s);
  }
  w[m].duration_s = fastest * 1.01;
  w[m - 1].duration_s = w[m + 1].duration_s = 0.6;
  const Preflight result = preflight(paperArm(), Board{}, plan.program);
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.message.find("accelerate"), std::string::npos) << result.message;
  EXPECT_THROW(toGcode(paperArm(), plan.program), PlanError);
}

TEST(ControlPlan, LiftsGoStraightUpFromWhereTheStrokeEnds) {
  PlanParams params;
  const auto strokes = boardStrokes({cross(), cross(), cross()}, kaiMean(), paperArm().pen, params);
  const auto path = toolPath(strokes, paperArm().pen, params);
  int lifts = 0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const bool last_pressed = path[i].pen_down && !path[i + 1].pen_down;
    if (!last_pressed) continue;
    // From the stroke's last pressed point up to the lift height, the pen stays over it.
    size_t k = i + 1;
    for (; k < path.size() && path[k].stroke == path[i].stroke &&
           path[k].character == path[i].character;
         ++k) {
      EXPECT_EQ(path[k].board_mm, path[i].board_mm) << k;
    }
    EXPECT_NEAR(path[k - 1].height_mm, paperArm().pen.lift_mm, 1e-9);
    ++lifts;
  }
  EXPECT_EQ(lifts, 6);
  EXPECT_EQ(path.back().board_mm, strokes.back().points_mm.back());
}

TEST(ControlPlan, GcodeIsInverseTimeWithinLimits) {
  const JobPlan plan = planJob({cross()}, kaiMean(), paperArm());
  ASSERT_TRUE(plan.preflight.ok);
  const auto lines = toGcode(paperArm(), plan.program);
  ASSERT_GT(lines.size(), plan.program.waypoints.size());
  EXPECT_EQ(lines[0], "G21 G90 G94");
  EXPECT_EQ(lines[2], "G93");
  EXPECT_EQ(lines.back(), "M2");
  double planned_s = 0;
  size_t motions = 0;
  for (size_t i = 3; i + 2 < lines.size(); ++i) {
    if (lines[i][0] == ';') continue;
    std::istringstream in(lines[i]);
    std::string word;
    in >> word;
    ASSERT_EQ(word, "G1") << lines[i];
    const char axes[] = {'X', 'Y', 'Z', 'A'};
    for (int j = 0; j < 4; ++j) {
      in >> word;
      ASSERT_EQ(word[0], axes[j]) << lines[i];
      const double deg = std::stod(word.substr(1));
      EXPECT_GE(deg * kDeg, paperArm().joints[j].min_rad - 1e-12);
      EXPECT_LE(deg * kDeg, paperArm().joints[j].max_rad + 1e-12);
    }
    in >> word;
    ASSERT_EQ(word[0], 'F') << lines[i];
    planned_s += 60 / std::stod(word.substr(1));
    ++motions;
  }
  EXPECT_EQ(motions, plan.program.waypoints.size() - 1);
  EXPECT_NEAR(planned_s, plan.program.duration_s, plan.program.duration_s * 1e-3);
  // What is printed, not what was planned, must keep the limits: velocities from the printed
  // degrees and feeds, and the change of mean velocity between moves (preflight's rule).
  std::vector<std::array<double, 4>> q;
  std::vector<double> t;
  for (size_t i = 1; i + 2 < lines.size(); ++i) {
    if (lines[i].rfind("G1 ", 0) != 0) continue;
    std::array<double, 4> values{};
    double feed = 0;
    std::sscanf(lines[i].c_str(), "G1 X%lf Y%lf Z%lf A%lf F%lf", &values[0], &values[1], &values[2],
                &values[3], &feed);
    q.push_back(values);
    t.push_back(60 / feed);
  }
  std::vector<std::array<double, 4>> v;
  for (size_t i = 1; i < q.size(); ++i) {
    std::array<double, 4> velocity{};
    for (int j = 0; j < 4; ++j) {
      velocity[j] = (q[i][j] - q[i - 1][j]) * kDeg / t[i];
      EXPECT_LE(std::abs(velocity[j]), paperArm().joints[j].max_velocity_rad_s * 1.001) << i;
    }
    v.push_back(velocity);
  }
  for (size_t i = 1; i < v.size(); ++i) {
    for (int j = 0; j < 4; ++j) {
      const double change = std::abs(v[i][j] - v[i - 1][j]);
      const double a = paperArm().joints[j].max_acceleration_rad_s2;
      EXPECT_LE(change, a * (t[i] + t[i + 1]) / 2 * 1.001) << i << " " << j;
      EXPECT_LE(change, 2 * a * std::min(t[i], t[i + 1]) * 1.001) << i << " " << j;
    }
  }
}

}  // namespace
}  // namespace shufa::control
