#include "control/kinematics.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <numbers>

namespace shufa::control {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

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

}  // namespace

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
    if (!(joint.max_velocity_rad_s > 0) || !(joint.max_acceleration_rad_s2 > 0)) {
      throw ArmError(where + ": velocity and acceleration limits must be positive");
    }
    arm.joints.push_back(joint);
  }
  return arm;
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

std::optional<std::vector<double>> inversePaperArm(const Arm& arm, const Eigen::Vector3d& tip_mm,
                                                   const std::vector<double>& near_rad) {
  const auto& j = arm.joints;
  const bool paper_shape = j.size() == 4 &&
                           std::abs(j[0].alpha_rad + std::numbers::pi / 2) < 1e-9 &&
                           std::abs(j[1].alpha_rad) < 1e-9 && std::abs(j[2].alpha_rad) < 1e-9 &&
                           std::abs(j[3].alpha_rad) < 1e-9;
  bool no_offsets = true;
  for (const auto& joint : j)
    no_offsets = no_offsets && joint.d_mm == 0 && joint.theta_offset_rad == 0;
  if (!paper_shape || !no_offsets) {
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

}  // namespace shufa::control
