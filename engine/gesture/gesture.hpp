// Gestures in: every source (Kinect v1 MSRC-12, Kinect v2 / NTU RGB+D, BVH, CSV and JSON
// point lists, browser Pointer Events) read into one trajectory type, the writing motion
// found, and the stroke reduced to the paper's 15-point representation (Section II-D).
#pragma once

#include <opencv2/core.hpp>

#include <istream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace shufa::gesture {

/// A file that cannot be imported. what() names the file and, where there is one, the line:
/// "right.csv:12: expected 81 columns, found 80".
class GestureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
  /// "file:line: reason", or "file: reason" when line is 0 (no line: unknown extension,
  /// unopenable file, a whole-recording check such as the straight-arm filter).
  GestureError(const std::string& file, int line, const std::string& reason)
      : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                           reason),
        file_(file),
        line_(line) {}
  /// The file and line named in what(); empty and 0 when built from a bare message.
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_ = 0;
};

/// One sample of a pen or hand. Positions in `Trajectory::units`, y up for skeleton sources
/// (camera frame), y down for screen sources (pointer events).
struct Sample {
  double time_s = 0;
  double x = 0, y = 0;
  std::optional<double> z;
  std::optional<double> pressure;    ///< 0..1
  std::optional<double> tilt_x_deg;  ///< Pointer Events tiltX
  std::optional<double> tilt_y_deg;  ///< Pointer Events tiltY
};

/// Where a trajectory came from and how to read it.
struct Trajectory {
  std::string source;           ///< "msrc12", "ntu", "bvh", "csv", "json", "pointer"
  std::string units;            ///< "m", "cm", "mm" or "px"
  bool y_down = false;          ///< true for screen coordinates
  std::string pointer_type;     ///< "mouse", "pen", "touch" for pointer events; else empty
  std::vector<Sample> samples;  ///< Time strictly increasing.
};

/// The joints of the writing arm in one skeleton frame (metres, camera frame, y up).
struct ArmFrame {
  double time_s = 0;
  cv::Point3d shoulder, elbow, wrist, hand;
};

/// The right arm of a skeleton recording, frame by frame.
struct ArmTrack {
  std::string source;  ///< "msrc12", "ntu", "bvh"
  std::vector<ArmFrame> frames;
};

/// Parameters of the skeleton-to-stroke steps; defaults follow the paper where it gives one.
struct GestureParams {
  double min_elbow_angle_deg = 150;  ///< Straight arm: shoulder-elbow-wrist angle above this.
  double min_straight_share = 0.8;   ///< Share of the writing motion that must be straight-armed.
  double start_speed_ratio = 0.2;    ///< Motion starts/stops where hand speed crosses this
                                     ///< share of its peak (after smoothing).
  double smoothing_s = 0.1;          ///< Moving-average window for the hand speed.
  int min_frames = 5;                ///< Fewer frames in the motion is an error.
  int points_per_stroke = 15;        ///< II-D: 15 equidistant points.
};

// ---- Readers. `name` is used in error messages only. Each throws GestureError for a bad
// file and never returns a partial result.

/// Kinect v1 / MSRC-12 .csv: space separated, time then 20 joints x (x y z w) per line.
ArmTrack readMsrc12(std::istream& in, const std::string& name);
/// Kinect v2 / NTU RGB+D .skeleton (the first tracked body of each frame).
ArmTrack readNtuSkeleton(std::istream& in, const std::string& name);
/// BVH: the right arm found by joint names (RightShoulder/RightArm, RightForeArm/RightElbow,
/// RightHand/RightWrist ...), positions by forward kinematics, converted to metres
/// (`units_per_metre`: BVH files are usually in cm).
ArmTrack readBvh(std::istream& in, const std::string& name, double units_per_metre = 100);
/// CSV point list: a header naming columns (t, x, y, optionally z, pressure, tilt_x, tilt_y;
/// t in seconds) then one sample per line; comma separated.
Trajectory readPointsCsv(std::istream& in, const std::string& name);
/// JSON point list: {"units": "px", "y_down": true, "points": [{"t":0,"x":..,"y":..}, ...]}
/// or a bare array of such points.
Trajectory readPointsJson(std::istream& in, const std::string& name);
/// Browser Pointer Events recording: {"events": [{"x","y","t" (ms), "pressure", "tiltX",
/// "tiltY", "pointerType", "type" ("pointerdown"|"pointermove"|"pointerup")}, ...]};
/// the samples between the first down and the following up.
Trajectory readPointerEvents(std::istream& in, const std::string& name);

/// Opens a file and reads it with the reader its extension and content call for
/// (.csv MSRC-12 or point list, .skeleton, .bvh, .json points or pointer events).
/// Skeleton files go through writingMotion(). Throws GestureError.
Trajectory importFile(const std::string& path, const GestureParams& params = {});

// ---- From a skeleton to a stroke.

/// Interior angle at the elbow between shoulder and wrist, degrees (180 = straight).
double elbowAngleDeg(const ArmFrame& frame);

/// The writing motion of a skeleton recording: start and stop found from the hand's speed,
/// accepted only if the arm is straight enough (params), projected on the frontal (x, y)
/// plane. Throws GestureError (naming `name`) when no straight-armed motion is found.
Trajectory writingMotion(const ArmTrack& track, const GestureParams& params,
                         const std::string& name);

/// Positions of the samples, in the trajectory's own units, y turned down (image
/// convention) so that gestures and decomposed strokes compare directly.
std::vector<cv::Point2d> planarPath(const Trajectory& trajectory);

/// Eq. 2: `count` equidistant points along the path, as the first point and the 14 deltas.
struct StrokeSamples {
  std::vector<cv::Point2d> points;  ///< Equidistant, start to end.
  std::vector<cv::Point2d> deltas;  ///< Eq. 2: points[0], then points[i] - points[i-1].
};
StrokeSamples sampleStroke(const std::vector<cv::Point2d>& path, int count = 15);

/// Eq. 3-4 with the printed Eq. 4 read as intended (NOTES section 2): alpha = |x'_end -
/// x'_start| / |x_end - x_start|, beta likewise in y, each 1 where the stored extent is
/// below `min_extent` (a vertical stroke has no x extent to scale).
struct StrokeScale {
  double alpha = 1, beta = 1;
};
StrokeScale strokeScale(cv::Point2d stored_start, cv::Point2d stored_end, cv::Point2d new_start,
                        cv::Point2d new_end, double min_extent = 1e-6);
/// The stored stroke's deltas scaled by (alpha, beta) and started at new_start (Eq. 3), in
/// Eq. 3's form: new_start, then (alpha dx_i, beta dy_i) for i = 1..14; strokePoints() turns
/// it into positions. alpha and beta are ratios of magnitudes, so the result runs in the
/// stored stroke's direction and ends at new_end only when both run the same way.
std::vector<cv::Point2d> scaledStroke(const StrokeSamples& stored, cv::Point2d new_start,
                                      cv::Point2d new_end, double min_extent = 1e-6);
/// Positions from an Eq. 2/3 list (a first point, then deltas): the running sum.
std::vector<cv::Point2d> strokePoints(const std::vector<cv::Point2d>& deltas);

}  // namespace shufa::gesture
