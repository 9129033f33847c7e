// Arms and their kinematics (Section II-F-2): an arm file's DH table and limits, forward
// kinematics from it, and the closed-form inverse of the paper's 4-axis arm derived from its
// DH table (docs/algorithms.md, "Kinematics"). Lengths in mm, angles in radians unless a
// name says _deg.
#pragma once

#include <Eigen/Geometry>

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace shufa::control {

class ArmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One revolute joint: standard DH row Rz(theta + offset) Tz(d) Tx(a) Rx(alpha), its range and
/// motion limits.
struct Joint {
  double a_mm = 0, alpha_rad = 0, d_mm = 0, theta_offset_rad = 0;
  double min_rad = 0, max_rad = 0;
  double max_velocity_rad_s = 0, max_acceleration_rad_s2 = 0;
  double link_radius_mm = 10;
};

struct Arm {
  std::string name, description;
  std::vector<Joint> joints;
};

/// Reads an arm file (assets/arms/*.json: joints[] with a_mm, alpha_deg, d_mm,
/// theta_offset_deg, min_deg, max_deg, max_velocity_deg_s, max_acceleration_deg_s2,
/// link_radius_mm); throws ArmError naming the file and the joint.
Arm readArm(const std::string& path);

/// The frame of every joint (index i: frame i, the base is frame 0) for joint values q.
std::vector<Eigen::Isometry3d> jointFrames(const Arm& arm, const std::vector<double>& q_rad);
/// The tool frame (the last DH frame) for joint values q.
Eigen::Isometry3d forwardKinematics(const Arm& arm, const std::vector<double>& q_rad);

/// Whether every value lies within its joint's range.
bool withinLimits(const Arm& arm, const std::vector<double>& q_rad);

/// The paper's arm (4 joints, alpha1 = -90 deg, the rest 0, no d): the joint values that put
/// the tool tip at `tip_mm` (base frame) with the last link horizontal (theta4 = -theta2 -
/// theta3, the paper's Eq. 11), the elbow solution within limits nearest `near_rad` (or the
/// first within limits); nullopt when the point is out of reach or every solution breaks a
/// limit. Throws ArmError for an arm of another shape.
std::optional<std::vector<double>> inversePaperArm(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                   const std::vector<double>& near_rad = {});

}  // namespace shufa::control
