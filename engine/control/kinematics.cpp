#include "control/kinematics.hpp"

#include "core/resources.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <numbers>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;
constexpr double kFullTurn_rad = 2 * std::numbers::pi;
constexpr double kFastest_rad_s = 3600 * kDeg, kFastest_rad_s2 = 1e6 * kDeg;  // far past any arm

double number(const nlohmann::json& joint, const char* key, double fallback, bool required,
              const std::string& where) {
  if (!joint.contains(key)) {
    if (required) throw ArmError(where + ": no \"" + key + "\"");
    return fallback;
  }
  if (!joint[key].is_number() || !std::isfinite(joint[key].get<double>())) {
    throw ArmError(where + ": \"" + key + "\" is not a number");
  }
  return joint[key].get<double>();
}

Eigen::Isometry3d dhTransform(const Joint& j, double q) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(q + j.theta_offset_rad, Eigen::Vector3d::UnitZ()));
  t.translate(Eigen::Vector3d(j.a_mm, 0, j.d_mm));
  t.rotate(Eigen::AngleAxisd(j.alpha_rad, Eigen::Vector3d::UnitX()));
  return t;
}

Pen readPen(const nlohmann::json& json, const std::string& where) {
  if (!json.is_object()) throw ArmError(where + ": not an object");
  Pen pen;
  pen.lift_mm = number(json, "lift_mm", pen.lift_mm, false, where);
  pen.depth_mm = number(json, "depth_mm", pen.depth_mm, false, where);
  pen.max_depth_mm = number(json, "max_depth_mm", pen.max_depth_mm, false, where);
  if (!(pen.lift_mm > 0) || !(pen.depth_mm >= 0) || !(pen.max_depth_mm >= pen.depth_mm)) {
    throw ArmError(where + ": needs lift_mm > 0 and 0 <= depth_mm <= max_depth_mm");
  }
  if (json.contains("width_to_depth_mm")) {
    const auto& curve = json["width_to_depth_mm"];
    if (!curve.is_array() || curve.empty() || curve.size() > 64) {
      throw ArmError(where + ": width_to_depth_mm must list 1 to 64 [width, depth] pairs");
    }
    pen.width_to_depth_mm.clear();
    for (const auto& pair : curve) {
      if (!pair.is_array() || pair.size() != 2 || !pair[0].is_number() || !pair[1].is_number()) {
        throw ArmError(where + ": width_to_depth_mm entries are [width_mm, depth_mm]");
      }
      const double width = pair[0].get<double>(), depth = pair[1].get<double>();
      if (!std::isfinite(width) || !std::isfinite(depth) || depth < 0 ||
          (!pen.width_to_depth_mm.empty() && !(width > pen.width_to_depth_mm.back().first))) {
        throw ArmError(where + ": width_to_depth_mm widths must ascend, depths be >= 0");
      }
      pen.width_to_depth_mm.emplace_back(width, depth);
    }
  }
  return pen;
}

}  // namespace

std::string defaultArmPath() {
  return core::resourcePath("SHUFA_ARM", "assets/arms/paper-4dof.json").string();
}

Arm readArm(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ArmError(path + ": cannot open the arm file");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& error) {
    throw ArmError(path + ": not JSON (" + std::string(error.what()) + ")");
  }
  if (!json.is_object() || !json.contains("joints") || !json["joints"].is_array() ||
      json["joints"].empty() || json["joints"].size() > 12) {
    throw ArmError(path + ": needs \"joints\", a list of 1 to 12 joints");
  }
  Arm arm;
  arm.name = json.value("name", "");
  arm.description = json.value("description", "");
  for (size_t i = 0; i < json["joints"].size(); ++i) {
    const auto& j = json["joints"][i];
    const std::string where = path + ": joint " + std::to_string(i + 1);
    if (!j.is_object()) throw ArmError(where + ": not an object");
    Joint joint;
    joint.a_mm = number(j, "a_mm", 0, true, where);
    joint.alpha_rad = number(j, "alpha_deg", 0, true, where) * kDeg;
    joint.d_mm = number(j, "d_mm", 0, false, where);
    joint.theta_offset_rad = number(j, "theta_offset_deg", 0, false, where) * kDeg;
    joint.min_rad = number(j, "min_deg", 0, true, where) * kDeg;
    joint.max_rad = number(j, "max_deg", 0, true, where) * kDeg;
    joint.max_velocity_rad_s = number(j, "max_velocity_deg_s", 0, true, where) * kDeg;
    joint.max_acceleration_rad_s2 = number(j, "max_acceleration_deg_s2", 0, true, where) * kDeg;
    joint.link_radius_mm = number(j, "link_radius_mm", 10, false, where);
    if (!(joint.min_rad < joint.max_rad)) throw ArmError(where + ": min_deg must be below max_deg");
    // A revolute joint turns at most a full turn each way; beyond, a limit is no limit.
    if (!(joint.min_rad >= -kFullTurn_rad && joint.max_rad <= kFullTurn_rad))
      throw ArmError(where + ": min_deg and max_deg lie within [-360, 360] degrees");
    if (!(joint.max_velocity_rad_s > 0) || !(joint.max_acceleration_rad_s2 > 0)) {
      throw ArmError(where + ": velocity and acceleration limits must be positive");
    }
    if (!(joint.max_velocity_rad_s <= kFastest_rad_s) ||
        !(joint.max_acceleration_rad_s2 <= kFastest_rad_s2))
      throw ArmError(where +
                     ": max_velocity_deg_s is at most 3600 and max_acceleration_deg_s2 "
                     "at most 1000000");
    arm.joints.push_back(joint);
  }
  if (json.contains("pen")) arm.pen = readPen(json["pen"], path + ": pen");
  arm.home_rad.assign(arm.joints.size(), 0);
  if (json.contains("home_deg")) {
    const auto& home = json["home_deg"];
    if (!home.is_array() || home.size() != arm.joints.size()) {
      throw ArmError(path + ": home_deg needs one value per joint");
    }
    for (size_t i = 0; i < home.size(); ++i) {
      if (!home[i].is_number()) throw ArmError(path + ": home_deg values are numbers");
      arm.home_rad[i] = home[i].get<double>() * kDeg;
    }
    if (!withinLimits(arm, arm.home_rad)) {
      throw ArmError(path + ": home_deg is outside the joint ranges");
    }
  }
  if (json.contains("homing_switches")) {
    if (!json["homing_switches"].is_boolean())
      throw ArmError(path + ": homing_switches is true or false");
    arm.homing_switches = json["homing_switches"].get<bool>();
  }
  return arm;
}

double depthForWidth(const Pen& pen, double width_mm) {
  const auto& curve = pen.width_to_depth_mm;
  if (curve.empty()) return std::min(pen.depth_mm, pen.max_depth_mm);
  double depth = curve.back().second;
  if (width_mm <= curve.front().first) {
    depth = curve.front().second;
  } else {
    for (size_t i = 1; i < curve.size(); ++i) {
      if (width_mm <= curve[i].first) {
        const auto& [w0, d0] = curve[i - 1];
        const auto& [w1, d1] = curve[i];
        depth = d0 + (d1 - d0) * (width_mm - w0) / (w1 - w0);
        break;
      }
    }
  }
  return std::clamp(depth, 0.0, pen.max_depth_mm);
}

double widthForDepth(const Pen& pen, double depth_mm) {
  constexpr double kNoCurveWidthMm = 2;
  const auto& curve = pen.width_to_depth_mm;
  if (curve.empty()) return kNoCurveWidthMm;
  if (depth_mm <= curve.front().second) return curve.front().first;
  for (size_t i = 1; i < curve.size(); ++i) {
    const auto& [w0, d0] = curve[i - 1];
    const auto& [w1, d1] = curve[i];
    if (depth_mm <= d1) return d1 > d0 ? w0 + (w1 - w0) * (depth_mm - d0) / (d1 - d0) : w1;
  }
  return curve.back().first;
}

std::vector<Eigen::Isometry3d> jointFrames(const Arm& arm, const std::vector<double>& q_rad) {
  if (q_rad.size() != arm.joints.size()) {
    throw ArmError("arm " + arm.name + " has " + std::to_string(arm.joints.size()) +
                   " joints, got " + std::to_string(q_rad.size()) + " values");
  }
  std::vector<Eigen::Isometry3d> frames = {Eigen::Isometry3d::Identity()};
  for (size_t i = 0; i < arm.joints.size(); ++i) {
    frames.push_back(frames.back() * dhTransform(arm.joints[i], q_rad[i]));
  }
  return frames;
}

Eigen::Isometry3d forwardKinematics(const Arm& arm, const std::vector<double>& q_rad) {
  return jointFrames(arm, q_rad).back();
}

bool withinLimits(const Arm& arm, const std::vector<double>& q_rad) {
  if (q_rad.size() != arm.joints.size()) return false;
  for (size_t i = 0; i < q_rad.size(); ++i) {
    if (!(q_rad[i] >= arm.joints[i].min_rad && q_rad[i] <= arm.joints[i].max_rad)) return false;
  }
  return true;
}

bool isPaperShape(const Arm& arm) {
  const auto& j = arm.joints;
  const bool paper_shape = j.size() == 4 &&
                           std::abs(j[0].alpha_rad + std::numbers::pi / 2) < 1e-9 &&
                           std::abs(j[1].alpha_rad) < 1e-9 && std::abs(j[2].alpha_rad) < 1e-9 &&
                           std::abs(j[3].alpha_rad) < 1e-9;
  bool no_offsets = true;
  for (const auto& joint : j)
    no_offsets = no_offsets && joint.d_mm == 0 && joint.theta_offset_rad == 0;
  return paper_shape && no_offsets;
}

std::optional<std::vector<double>> inversePaperArm(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                   const std::vector<double>& near_rad) {
  const auto& j = arm.joints;
  if (!isPaperShape(arm)) {
    throw ArmError("arm " + arm.name +
                   " is not of the paper's shape (4 joints, alpha -90 0 0 0, no d)");
  }
  // From the DH table: the tip lies at radial distance r = a1 + a2 c2 + a3 c23 + a4 c234 and
  // height z = -(a2 s2 + a3 s23 + a4 s234); with theta4 = -theta2 - theta3 the last link is
  // horizontal, leaving a two-link problem in (R, Z) = (r - a1 - a4, -z).
  const double theta1 = std::atan2(tip_mm.y(), tip_mm.x());
  const double r = std::hypot(tip_mm.x(), tip_mm.y());
  const double R = r - j[0].a_mm - j[3].a_mm, Z = -tip_mm.z();
  const double a2 = j[1].a_mm, a3 = j[2].a_mm;
  const double c3 = (R * R + Z * Z - a2 * a2 - a3 * a3) / (2 * a2 * a3);
  if (c3 < -1 - 1e-12 || c3 > 1 + 1e-12) return std::nullopt;
  std::optional<std::vector<double>> best;
  double best_distance = 0;
  for (double sign : {1.0, -1.0}) {
    const double theta3 = sign * std::acos(std::clamp(c3, -1.0, 1.0));
    const double theta2 =
        std::atan2(Z, R) - std::atan2(a3 * std::sin(theta3), a2 + a3 * std::cos(theta3));
    std::vector<double> q = {theta1, std::remainder(theta2, 2 * std::numbers::pi), theta3, 0};
    q[3] = -q[1] - q[2];
    if (!withinLimits(arm, q)) continue;
    double distance = 0;
    for (size_t i = 0; i < near_rad.size() && i < q.size(); ++i)
      distance += std::abs(q[i] - near_rad[i]);
    if (!best || distance < best_distance) {
      best = q;
      best_distance = distance;
    }
  }
  return best;
}

namespace {

std::vector<double> clampedToLimits(const Arm& arm, std::vector<double> q) {
  for (size_t i = 0; i < q.size(); ++i) {
    q[i] = std::clamp(q[i], arm.joints[i].min_rad, arm.joints[i].max_rad);
  }
  return q;
}

std::vector<std::vector<double>> numericSeeds(const Arm& arm, const std::vector<double>& near_rad,
                                              int extra_seeds) {
  std::vector<std::vector<double>> seeds;
  if (near_rad.size() == arm.joints.size()) seeds.push_back(clampedToLimits(arm, near_rad));
  std::vector<double> middle;
  for (const auto& joint : arm.joints) middle.push_back((joint.min_rad + joint.max_rad) / 2);
  seeds.push_back(middle);
  // Fixed points of a low-discrepancy sequence over the ranges: deterministic and spread.
  for (int s = 1; s <= extra_seeds; ++s) {
    std::vector<double> seed;
    for (size_t i = 0; i < arm.joints.size(); ++i) {
      const double golden = std::fmod(s * (0.6180339887 + 0.1 * static_cast<double>(i)), 1.0);
      const auto& joint = arm.joints[i];
      seed.push_back(joint.min_rad + (0.1 + 0.8 * golden) * (joint.max_rad - joint.min_rad));
    }
    seeds.push_back(seed);
  }
  return seeds;
}

/// Position error and tool axis for joint values q.
struct TipState {
  std::vector<Eigen::Isometry3d> frames;
  Eigen::Vector3d error;
  Eigen::Vector3d tool_x;
};

TipState tipState(const Arm& arm, const Eigen::Vector3d& tip_mm, const std::vector<double>& q) {
  TipState state;
  state.frames = jointFrames(arm, q);
  state.error = tip_mm - state.frames.back().translation();
  state.tool_x = state.frames.back().rotation().col(0);
  return state;
}

/// One seed's Levenberg-Marquardt descent on the position, with the approach objective
/// stepped in the position task's null space once within 1 mm; the final joint values.
std::vector<double> descend(const Arm& arm, const Eigen::Vector3d& tip_mm,
                            const Eigen::Vector3d& approach, std::vector<double> q,
                            const NumericIkParams& params) {
  const int n = static_cast<int>(q.size());
  double lambda = 1e-3;
  TipState state = tipState(arm, tip_mm, q);
  for (int iteration = 0; iteration < params.max_iterations && lambda < 1e8; ++iteration) {
    const Eigen::Vector3d tip = state.frames.back().translation();
    Eigen::MatrixXd jacobian(3, n);
    Eigen::VectorXd gradient(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d axis = state.frames[i].rotation().col(2);
      jacobian.col(i) = axis.cross(tip - state.frames[i].translation());
      gradient(i) = (state.tool_x - approach).dot(axis.cross(state.tool_x));
    }
    const Eigen::Matrix3d jjt = jacobian * jacobian.transpose();
    const double damping = params.damping + lambda * jjt.trace() / 3;
    const Eigen::MatrixXd pseudo_inverse =
        jacobian.transpose() * (jjt + damping * Eigen::Matrix3d::Identity()).inverse();
    const double error_mm = state.error.norm();
    Eigen::VectorXd step = pseudo_inverse * state.error;
    if (error_mm < 1) {
      const Eigen::MatrixXd null_space =
          Eigen::MatrixXd::Identity(n, n) - pseudo_inverse * jacobian;
      const Eigen::VectorXd secondary = -params.approach_gain * (null_space * gradient);
      if (error_mm < params.tolerance_mm && secondary.norm() < 1e-10) break;
      step += secondary;
    }
    std::vector<double> trial = q;
    for (int i = 0; i < n; ++i) trial[i] += std::clamp(step(i), -0.3, 0.3);
    trial = clampedToLimits(arm, trial);
    TipState next = tipState(arm, tip_mm, trial);
    if (next.error.norm() < error_mm || error_mm < 1) {
      q = std::move(trial);
      state = std::move(next);
      lambda = std::max(lambda / 3, 1e-12);
    } else {
      lambda *= 4;
    }
  }
  return q;
}

}  // namespace

std::optional<std::vector<double>> inverseNumeric(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                  const Eigen::Vector3d& approach,
                                                  const std::vector<double>& near_rad,
                                                  const NumericIkParams& params) {
  if (arm.joints.empty()) throw ArmError("arm " + arm.name + " has no joints");
  const Eigen::Vector3d unit_approach =
      approach.norm() > 0 ? Eigen::Vector3d(approach.normalized()) : Eigen::Vector3d::UnitX();
  // The approach is a preference: when no seed meets it within limits, position alone.
  NumericIkParams position_only = params;
  position_only.approach_gain = 0;
  position_only.extra_seeds = params.extra_seeds * 4;
  for (const NumericIkParams& attempt : {params, position_only}) {
    for (const auto& seed : numericSeeds(arm, near_rad, attempt.extra_seeds)) {
      // The approach objective can keep a joint pressed on its limit; a last descent on the
      // position alone then settles it.
      const auto q = descend(arm, tip_mm, unit_approach,
                             descend(arm, tip_mm, unit_approach, seed, attempt), position_only);
      const double error_mm = (tip_mm - forwardKinematics(arm, q).translation()).norm();
      if (error_mm < params.tolerance_mm * 10 && withinLimits(arm, q)) return q;
    }
  }
  return std::nullopt;
}

std::optional<std::vector<double>> inverseKinematics(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                     const Eigen::Vector3d& approach,
                                                     const std::vector<double>& near_rad) {
  if (isPaperShape(arm)) return inversePaperArm(arm, tip_mm, near_rad);
  return inverseNumeric(arm, tip_mm, approach, near_rad);
}

}  // namespace shufa::control
