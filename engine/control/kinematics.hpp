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

/// The pen or brush at the tool tip: how high it travels and how deep it presses.
struct Pen {
  double lift_mm = 15;      ///< Travel height above the board between strokes.
  double depth_mm = 1;      ///< Fixed depth for strokes without a width (the paper's fixed value).
  double max_depth_mm = 8;  ///< Never pressed deeper.
  /// Written width (mm) -> depth (mm), piecewise linear and clamped at both ends; ascending.
  std::vector<std::pair<double, double>> width_to_depth_mm = {{0.5, 0.2}, {3, 1.5}, {12, 7}};
};

struct Arm {
  std::string name, description;
  std::vector<Joint> joints;
  Pen pen;
  std::vector<double> home_rad;  ///< Where the arm rests at power-on; all 0 when not given.
  /// Whether its controller can home it ($H): switches that find home_rad.
  bool homing_switches = false;
};

/// The depth that writes a line `width_mm` wide with this pen (its width_to_depth_mm curve).
double depthForWidth(const Pen& pen, double width_mm);
/// The width a pen pressed `depth_mm` in writes: the curve read backwards (it rises with
/// width), clamped to its ends; without a curve, a 2 mm line.
double widthForDepth(const Pen& pen, double depth_mm);

/// Reads an arm file (assets/arms/*.json: joints[] with a_mm, alpha_deg, d_mm,
/// theta_offset_deg, min_deg, max_deg, max_velocity_deg_s, max_acceleration_deg_s2,
/// link_radius_mm; optional pen {lift_mm, depth_mm, max_depth_mm, width_to_depth_mm:
/// [[w, d], ...]}; optional home_deg, one value per joint within its range; optional
/// homing_switches, true when $H finds home_deg); throws ArmError
/// naming the file and the joint or field.
Arm readArm(const std::string& path);

/// The shipped arm file ($SHUFA_ARM, else the source tree's assets/arms/paper-4dof.json).
std::string defaultArmPath();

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

/// Whether an arm has the paper's shape, so that inversePaperArm applies.
bool isPaperShape(const Arm& arm);

/// Settings of the numeric inverse.
struct NumericIkParams {
  double tolerance_mm = 1e-8;  ///< Position error accepted.
  int max_iterations = 300;    ///< Per seed.
  double damping = 1e-9;       ///< Least damping of the normal equations (mm^2).
  double approach_gain = 0.5;  ///< Step along the secondary objective, per iteration.
  int extra_seeds = 16;        ///< Deterministic seeds tried after near_rad and mid-range.
};

/// Numeric inverse for any DH arm: joint values within limits that put the tool tip at
/// `tip_mm`, the tool's x axis (the last link) as close to the unit vector `approach` as the
/// arm's spare freedom allows (in the null space of the position task). Levenberg-Marquardt
/// from `near_rad`, then the middle of the ranges, then fixed seeds; nullopt when none
/// reaches the tolerance within limits.
std::optional<std::vector<double>> inverseNumeric(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                  const Eigen::Vector3d& approach,
                                                  const std::vector<double>& near_rad = {},
                                                  const NumericIkParams& params = {});

/// The inverse used for planning: closed form for the paper's shape (its last link is kept
/// level whatever `approach`), numeric otherwise.
std::optional<std::vector<double>> inverseKinematics(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                     const Eigen::Vector3d& approach,
                                                     const std::vector<double>& near_rad = {});

}  // namespace shufa::control
