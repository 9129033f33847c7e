// From a skeleton recording to the writing motion: the paper accepts only straight-arm
// gestures (II-B) and keeps the right hand's planar trajectory. Start and stop come from the
// hand's speed, because a demonstrator stands still before and after a stroke.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "gesture/gesture.hpp"

namespace shufa::gesture {
namespace {

double planarDistance(const cv::Point3d& a, const cv::Point3d& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

/// Hand speed in the frontal plane at every frame: central differences inside, one-sided at
/// the ends, each over its real time step (an NTU gap makes a longer step, not a jump).
std::vector<double> handSpeeds(const std::vector<ArmFrame>& frames) {
  const size_t n = frames.size();
  std::vector<double> speeds(n);
  for (size_t i = 0; i < n; ++i) {
    const size_t before = i == 0 ? 0 : i - 1;
    const size_t after = i + 1 == n ? i : i + 1;
    speeds[i] = planarDistance(frames[after].hand, frames[before].hand) /
                (frames[after].time_s - frames[before].time_s);
  }
  return speeds;
}

/// Moving average over the frames within +-window/2 of each frame's time: Kinect joints
/// jitter by millimetres a frame, which a raw speed threshold would read as motion.
std::vector<double> smoothed(const std::vector<double>& values, const std::vector<ArmFrame>& frames,
                             double window_s) {
  std::vector<double> out(values.size());
  size_t first = 0, last = 0;  // window [first, last)
  double sum = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    const double t = frames[i].time_s;
    while (last < values.size() && frames[last].time_s <= t + window_s / 2) sum += values[last++];
    while (frames[first].time_s < t - window_s / 2) sum -= values[first++];
    out[i] = sum / static_cast<double>(last - first);
  }
  return out;
}

struct Segment {
  size_t first = 0, last = 0;  // inclusive
  size_t frames() const { return last - first + 1; }
};

/// Maximal runs of frames whose smoothed speed reaches the threshold.
std::vector<Segment> movingSegments(const std::vector<double>& speed, double threshold) {
  std::vector<Segment> segments;
  for (size_t i = 0; i < speed.size(); ++i) {
    if (speed[i] < threshold) continue;
    if (!segments.empty() && segments.back().last + 1 == i) {
      segments.back().last = i;
    } else {
      segments.push_back({i, i});
    }
  }
  return segments;
}

double straightShare(const std::vector<ArmFrame>& frames, const Segment& segment,
                     double min_angle_deg) {
  size_t straight = 0;
  for (size_t i = segment.first; i <= segment.last; ++i) {
    // A NaN angle (joints on top of each other) fails the comparison: not straight.
    if (elbowAngleDeg(frames[i]) > min_angle_deg) ++straight;
  }
  return static_cast<double>(straight) / static_cast<double>(segment.frames());
}

double pathLength(const std::vector<ArmFrame>& frames, const Segment& segment) {
  double length = 0;
  for (size_t i = segment.first; i < segment.last; ++i) {
    length += planarDistance(frames[i + 1].hand, frames[i].hand);
  }
  return length;
}

void checkTrack(const ArmTrack& track, const GestureParams& params, const std::string& name) {
  if (params.min_frames < 2 || !(params.start_speed_ratio > 0 && params.start_speed_ratio < 1) ||
      !(params.smoothing_s >= 0) || !(params.min_straight_share >= 0)) {
    throw std::invalid_argument("writingMotion: bad GestureParams");
  }
  if (track.frames.size() < static_cast<size_t>(params.min_frames)) {
    throw GestureError(name, 0,
                       "too few frames: " + std::to_string(track.frames.size()) +
                           " (need at least " + std::to_string(params.min_frames) + ")");
  }
  for (size_t i = 0; i < track.frames.size(); ++i) {
    const ArmFrame& f = track.frames[i];
    for (const auto& p : {f.shoulder, f.elbow, f.wrist, f.hand}) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        throw GestureError(name, 0, "frame " + std::to_string(i) + " has a non-finite joint");
      }
    }
    if (i > 0 && !(f.time_s > track.frames[i - 1].time_s)) {
      throw GestureError(name, 0, "frame " + std::to_string(i) + ": time does not increase");
    }
  }
}

Trajectory toTrajectory(const ArmTrack& track, const Segment& segment) {
  Trajectory trajectory{track.source, "m", false, "", {}};
  for (size_t i = segment.first; i <= segment.last; ++i) {
    const ArmFrame& frame = track.frames[i];
    Sample sample;
    sample.time_s = frame.time_s;
    sample.x = frame.hand.x;
    sample.y = frame.hand.y;
    sample.z = frame.hand.z;  // kept for reference; planarPath() uses x and y only
    trajectory.samples.push_back(sample);
  }
  return trajectory;
}

std::string rejection(const std::vector<ArmFrame>& frames, const std::vector<Segment>& segments,
                      const GestureParams& params) {
  const Segment* longest = nullptr;
  for (const auto& segment : segments) {
    if (!longest || segment.frames() > longest->frames()) longest = &segment;
  }
  std::ostringstream reason;
  if (!longest || longest->frames() < static_cast<size_t>(params.min_frames)) {
    reason << "no writing motion of at least " << params.min_frames << " frames (longest "
           << (longest ? longest->frames() : 0) << ")";
    return reason.str();
  }
  reason << "arm not straight: in the motion of frames " << longest->first << "-" << longest->last
         << " only "
         << std::lround(100 * straightShare(frames, *longest, params.min_elbow_angle_deg))
         << "% of frames have an elbow angle above " << params.min_elbow_angle_deg << " deg (need "
         << std::lround(100 * params.min_straight_share) << "%)";
  return reason.str();
}

}  // namespace

double elbowAngleDeg(const ArmFrame& frame) {
  const cv::Point3d upper = frame.shoulder - frame.elbow;
  const cv::Point3d lower = frame.wrist - frame.elbow;
  if (cv::norm(upper) == 0 || cv::norm(lower) == 0) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  // atan2 of cross and dot stays accurate near 180 degrees, where acos of the dot does not.
  return std::atan2(cv::norm(upper.cross(lower)), upper.dot(lower)) * 180 / CV_PI;
}

Trajectory writingMotion(const ArmTrack& track, const GestureParams& params,
                         const std::string& name) {
  checkTrack(track, params, name);
  const auto speed = smoothed(handSpeeds(track.frames), track.frames, params.smoothing_s);
  const double peak = *std::max_element(speed.begin(), speed.end());
  if (!(peak > 0)) throw GestureError(name, 0, "the hand never moves");
  const auto segments = movingSegments(speed, params.start_speed_ratio * peak);
  // Of the straight-armed motions long enough, the one that travels furthest is the stroke;
  // shorter ones are the arm being raised or lowered, or jitter.
  const Segment* best = nullptr;
  for (const auto& segment : segments) {
    if (segment.frames() < static_cast<size_t>(params.min_frames)) continue;
    if (straightShare(track.frames, segment, params.min_elbow_angle_deg) <
        params.min_straight_share) {
      continue;
    }
    if (!best || pathLength(track.frames, segment) > pathLength(track.frames, *best)) {
      best = &segment;
    }
  }
  if (!best) throw GestureError(name, 0, rejection(track.frames, segments, params));
  return toTrajectory(track, *best);
}

std::vector<cv::Point2d> planarPath(const Trajectory& trajectory) {
  std::vector<cv::Point2d> path;
  path.reserve(trajectory.samples.size());
  for (const auto& sample : trajectory.samples) {
    path.emplace_back(sample.x, trajectory.y_down ? sample.y : -sample.y);
  }
  return path;
}

}  // namespace shufa::gesture
