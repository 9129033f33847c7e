#include <algorithm>

#include "render/render.hpp"

namespace shufa::render {

std::vector<double> waypointTimes(const control::JointProgram& program) {
  std::vector<double> times;
  times.reserve(program.waypoints.size());
  double t = 0;
  for (size_t i = 0; i < program.waypoints.size(); ++i) {
    if (i > 0) t += program.waypoints[i].duration_s;
    times.push_back(t);
  }
  return times;
}

namespace {

/// The move in progress at t: the waypoint it ends at (>= 1) and how far along it is.
std::pair<size_t, double> moveAt(const std::vector<double>& times, double t_s) {
  const auto after = std::upper_bound(times.begin(), times.end(), t_s);
  if (after == times.begin()) return {1, 0};
  if (after == times.end()) return {times.size() - 1, 1};
  const size_t end = static_cast<size_t>(after - times.begin());
  const double span = times[end] - times[end - 1];
  return {end, span > 0 ? (t_s - times[end - 1]) / span : 1};
}

}  // namespace

std::vector<double> jointsAt(const control::JointProgram& program, double t_s) {
  const auto& w = program.waypoints;
  if (w.empty()) throw RenderError("the program has no waypoints");
  if (w.size() == 1) return w.front().q_rad;
  const auto [end, fraction] = moveAt(waypointTimes(program), t_s);
  const auto& a = w[end - 1].q_rad;
  const auto& b = w[end].q_rad;
  if (a.size() != b.size()) throw RenderError("waypoints with different joint counts");
  std::vector<double> q(a.size());
  for (size_t j = 0; j < q.size(); ++j) q[j] = a[j] + (b[j] - a[j]) * fraction;
  return q;
}

}  // namespace shufa::render
