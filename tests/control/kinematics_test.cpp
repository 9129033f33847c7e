// The paper's arm: forward kinematics against the tip formula derived by hand from Table II
// (NOTES section 2), and the closed-form inverse checked by forward kinematics.
#include "control/kinematics.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

const Arm& paperArm() {
  static const Arm arm = readArm(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json");
  return arm;
}

// r = a1 + a2 c2 + a3 c23 + a4 c234, z = -(a2 s2 + a3 s23 + a4 s234), at azimuth theta1.
Eigen::Vector3d tipByHand(double t1, double t2, double t3, double t4) {
  const double r =
      150 + 375 * std::cos(t2) + 354 * std::cos(t2 + t3) + 175 * std::cos(t2 + t3 + t4);
  const double z = -(375 * std::sin(t2) + 354 * std::sin(t2 + t3) + 175 * std::sin(t2 + t3 + t4));
  return {r * std::cos(t1), r * std::sin(t1), z};
}

TEST(ControlKinematics, ReadsThePapersArm) {
  const Arm& arm = paperArm();
  ASSERT_EQ(arm.joints.size(), 4u);
  EXPECT_DOUBLE_EQ(arm.joints[1].a_mm, 375);
  EXPECT_NEAR(arm.joints[0].alpha_rad, -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(arm.joints[3].max_rad, 45 * kDeg, 1e-12);
}

TEST(ControlKinematics, ForwardMatchesTheTipFormula) {
  // Stretched out along x0: 150 + 375 + 354 + 175.
  EXPECT_TRUE(forwardKinematics(paperArm(), {0, 0, 0, 0})
                  .translation()
                  .isApprox(Eigen::Vector3d(1054, 0, 0), 1e-9));
  // Upper arm straight down (z0 up, y1 down: theta2 = +90 deg lowers it), forearm level.
  const Eigen::Vector3d down =
      forwardKinematics(paperArm(), {0, 90 * kDeg, -90 * kDeg, 0}).translation();
  EXPECT_NEAR(down.x(), 150 + 354 + 175, 1e-9);
  EXPECT_NEAR(down.z(), -375, 1e-9);
  std::mt19937 random(3);
  std::uniform_real_distribution<double> angle(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const double t1 = angle(random) * 2, t2 = angle(random) * 1.5, t3 = angle(random) * 1.5,
                 t4 = angle(random) * 0.7;
    const Eigen::Vector3d fk = forwardKinematics(paperArm(), {t1, t2, t3, t4}).translation();
    EXPECT_LT((fk - tipByHand(t1, t2, t3, t4)).norm(), 1e-9);
  }
}

TEST(ControlKinematics, InverseRoundTripsThroughForward) {
  std::mt19937 random(4);
  std::uniform_real_distribution<double> unit(-1, 1);
  int solved = 0;
  for (int i = 0; i < 500; ++i) {
    // Reachable by construction: a pose within the limits with the last link level.
    const double t1 = unit(random) * 110 * kDeg, t2 = unit(random) * 80 * kDeg,
                 t3 = unit(random) * 80 * kDeg;
    if (std::abs(t2 + t3) > 44 * kDeg) continue;
    const Eigen::Vector3d target = tipByHand(t1, t2, t3, -t2 - t3);
    const auto q = inversePaperArm(paperArm(), target);
    ASSERT_TRUE(q.has_value()) << target.transpose();
    EXPECT_TRUE(withinLimits(paperArm(), *q));
    EXPECT_NEAR((*q)[3], -(*q)[1] - (*q)[2], 1e-12);
    EXPECT_LT((forwardKinematics(paperArm(), *q).translation() - target).norm(), 1e-6);
    ++solved;
  }
  EXPECT_GT(solved, 100);
}

TEST(ControlKinematics, OutOfReachOrLimitsGivesNothing) {
  EXPECT_FALSE(inversePaperArm(paperArm(), {2000, 0, 0}).has_value());     // beyond 1054 mm
  EXPECT_FALSE(inversePaperArm(paperArm(), {-600, 0, -100}).has_value());  // behind: theta1 180
  EXPECT_FALSE(withinLimits(paperArm(), {0, 0, 0, 50 * kDeg}));
  EXPECT_FALSE(withinLimits(paperArm(), {0, 0, 0}));
}

TEST(ControlKinematics, BadArmFilesNameFileAndJoint) {
  const auto path = std::filesystem::temp_directory_path() / "shufa-bad-arm.json";
  std::ofstream(path) << R"({"joints": [{"a_mm": 1, "alpha_deg": 0, "min_deg": 10, "max_deg": 5,
      "max_velocity_deg_s": 1, "max_acceleration_deg_s2": 1}]})";
  try {
    readArm(path.string());
    ADD_FAILURE() << "accepted min above max";
  } catch (const ArmError& error) {
    EXPECT_NE(std::string(error.what()).find(path.string() + ": joint 1"), std::string::npos)
        << error.what();
  }
  std::ofstream(path) << "{";
  EXPECT_THROW(readArm(path.string()), ArmError);
  std::filesystem::remove(path);
  EXPECT_THROW(readArm("/no/such/arm.json"), ArmError);
}

// A 4-joint arm of another shape (offsets, a twisted wrist): only the numeric inverse applies.
Arm otherArm() {
  Arm arm;
  arm.name = "other";
  const double limits[4][2] = {{-170, 170}, {-100, 100}, {-135, 135}, {-120, 120}};
  const double a[4] = {50, 300, 250, 80}, alpha[4] = {-90, 0, 0, 90}, d[4] = {120, 0, 20, 0};
  for (int i = 0; i < 4; ++i) {
    Joint joint;
    joint.a_mm = a[i];
    joint.alpha_rad = alpha[i] * kDeg;
    joint.d_mm = d[i];
    joint.min_rad = limits[i][0] * kDeg;
    joint.max_rad = limits[i][1] * kDeg;
    joint.max_velocity_rad_s = joint.max_acceleration_rad_s2 = 1;
    arm.joints.push_back(joint);
  }
  return arm;
}

TEST(ControlKinematics, NumericInverseRoundTripsOnAnotherArm) {
  const Arm arm = otherArm();
  EXPECT_FALSE(isPaperShape(arm));
  EXPECT_THROW(inversePaperArm(arm, {300, 0, 0}), ArmError);
  std::mt19937 random(5);
  std::uniform_real_distribution<double> unit(-0.9, 0.9);
  int solved = 0;
  for (int i = 0; i < 100; ++i) {
    std::vector<double> pose;
    for (const auto& joint : arm.joints) pose.push_back(unit(random) * joint.max_rad);
    const Eigen::Vector3d target = forwardKinematics(arm, pose).translation();
    const auto q = inverseKinematics(arm, target, Eigen::Vector3d::UnitX());
    ASSERT_TRUE(q.has_value()) << target.transpose();
    EXPECT_TRUE(withinLimits(arm, *q));
    EXPECT_LT((forwardKinematics(arm, *q).translation() - target).norm(), 1e-6);
    ++solved;
  }
  EXPECT_EQ(solved, 100);
  EXPECT_FALSE(inverseNumeric(arm, {5000, 0, 0}, Eigen::Vector3d::UnitX()).has_value());
}

TEST(ControlKinematics, NumericInverseAgreesWithTheClosedForm) {
  // On the paper's arm the spare freedom (the last link's pitch) is spent pointing the last
  // link along x0, which levels it: the closed form's theta4 = -theta2 - theta3.
  std::mt19937 random(6);
  std::uniform_real_distribution<double> unit(-1, 1);
  int compared = 0;
  for (int i = 0; i < 200 && compared < 40; ++i) {
    const Eigen::Vector3d target(900 + 60 * unit(random), 300 * unit(random), 250 * unit(random));
    const auto closed = inversePaperArm(paperArm(), target);
    if (!closed) continue;
    const auto numeric = inverseNumeric(paperArm(), target, Eigen::Vector3d::UnitX(), *closed);
    ASSERT_TRUE(numeric.has_value()) << target.transpose();
    EXPECT_LT((forwardKinematics(paperArm(), *numeric).translation() - target).norm(), 1e-6);
    for (int j = 0; j < 4; ++j) EXPECT_NEAR((*numeric)[j], (*closed)[j], 1e-4) << j;
    ++compared;
  }
  EXPECT_EQ(compared, 40);
}

TEST(ControlKinematics, PenCurveInterpolatesAndClamps) {
  Pen pen;
  pen.width_to_depth_mm = {{1, 0.5}, {5, 2.5}};
  pen.max_depth_mm = 2;
  EXPECT_DOUBLE_EQ(depthForWidth(pen, 0.2), 0.5);
  EXPECT_DOUBLE_EQ(depthForWidth(pen, 3), 1.5);
  EXPECT_DOUBLE_EQ(depthForWidth(pen, 9), 2);  // past the curve, and capped at max_depth
  EXPECT_GT(paperArm().pen.lift_mm, 0);
  EXPECT_EQ(paperArm().pen.width_to_depth_mm.size(), 3u);
}

TEST(ControlKinematics, WidthForDepthReadsThePenCurveBackwards) {
  Pen pen;
  pen.width_to_depth_mm = {{1, 0.5}, {5, 2.5}, {9, 3}};
  pen.max_depth_mm = 10;
  EXPECT_DOUBLE_EQ(widthForDepth(pen, 1.5), 3);      // halfway along the first piece
  EXPECT_DOUBLE_EQ(widthForDepth(pen, 2.75), 7);     // halfway along the second
  EXPECT_DOUBLE_EQ(widthForDepth(pen, 0.1), 1);      // shallower than the curve: its narrowest
  EXPECT_DOUBLE_EQ(widthForDepth(pen, 4), 9);        // deeper: its widest
  for (double width = 1; width <= 9; width += 0.25)  // the two are inverses along the curve
    EXPECT_NEAR(widthForDepth(pen, depthForWidth(pen, width)), width, 1e-12) << width;
  Pen no_curve;
  no_curve.width_to_depth_mm.clear();
  EXPECT_DOUBLE_EQ(widthForDepth(no_curve, 1), 2);
}

}  // namespace
}  // namespace shufa::control
