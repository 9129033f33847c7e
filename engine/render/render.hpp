// The preview of a job: where the arm is at time t, the ink it has laid down by
// then, the flat paper view of the written character, and an off-screen OpenGL ES 3 view of
// the arm, board, pen and ink through EGL (Mesa's llvmpipe on machines without a GPU).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/kinematics.hpp"
#include "control/plan.hpp"

namespace shufa::render {

class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------------------------
// Timeline: the program as the controller runs it (joints linear in time within a move).

/// When each waypoint is reached: times_s[0] = 0 at the first (approach) waypoint, then the
/// running sum of the moves' durations.
std::vector<double> waypointTimes(const control::JointProgram& program);

/// The joints at time t (clamped to [0, duration]), interpolated linearly between waypoints
/// as G93 moves run.
std::vector<double> jointsAt(const control::JointProgram& program, double t_s);

/// The program a G-code job (control::toGcode's dialect: G21, G90, G93/G94, G1 with axes X Y
/// Z A B C as the arm's joints in degrees, F) makes the arm run: one waypoint per G1, timed by
/// its inverse-time F (the first, G94 move is the approach and takes no time), tip and board
/// point from forward kinematics on `board`, the pen down where the tip is at or into the
/// board. `; character C stroke S, job stroke K` comments name the strokes. Throws RenderError
/// naming the line for anything else (a missing axis, a G94 move after the first, an unknown word).
/// `waypoint_of_line`, if given, gets for each line the waypoint its move (or the last move
/// before it) reaches, -1 before the first: how far an acknowledged line has taken the arm.
control::JointProgram programFromGcode(const std::vector<std::string>& lines,
                                       const control::Arm& arm, const control::Board& board = {},
                                       std::vector<int>* waypoint_of_line = nullptr);

// ---------------------------------------------------------------------------------------------
// Ink: what the pen leaves on the board.

/// One continuous pen-down stretch: board points (mm) and the ink width at each (mm), from
/// the pen's depth through the arm's width-to-depth curve read backwards.
struct InkStroke {
  int character = -1, stroke = -1;
  std::vector<cv::Point2d> points_mm;
  std::vector<double> width_mm;
};

/// The ink laid down by time t: the pen-down stretches of the waypoints reached, the move in
/// progress cut where the tip is at t.
std::vector<InkStroke> inkUpTo(const control::Arm& arm, const control::JointProgram& program,
                               double t_s);

/// Draws ink into an image (CV_8U, ink 0 on paper 255) through a board-mm-to-pixel map: each
/// segment as a filled quad between round footprints of its ends' widths.
struct BoardToImage {
  cv::Point2d offset_px{0, 0};  ///< Pixel of board (0, 0).
  double px_per_mm = 1;
  cv::Point2d operator()(const cv::Point2d& board_mm) const {
    return offset_px + board_mm * px_per_mm;
  }
};
void drawInk(cv::Mat& image, const std::vector<InkStroke>& ink, const BoardToImage& map);

/// The flat paper view of what the robot wrote, in the input image's frame and size: each
/// character's ink mapped back from its cell onto its box in the input (the inverse of the
/// planner's placement, control::cellCorner and the box fit), so that it lies over the input.
cv::Mat paperView(const std::vector<InkStroke>& ink, const std::vector<cv::Rect2d>& boxes_px,
                  const control::Layout& layout, const cv::Size& input_size);

// ---------------------------------------------------------------------------------------------
// The 3D view.

/// An orbiting camera around `target_mm` (base frame, z up): the eye at target +
/// distance (cos el cos az, cos el sin az, sin el), looking at the target, z up on screen.
/// The default frames the paper arm (plinth to its highest joint, at home and writing) and
/// the default board (Scene's 400 x 300 mm) in 640 x 480, seen from behind the arm's left.
struct Camera {
  double azimuth_deg = 230;   ///< Around z; 180 looks along +x, at the board from behind the arm.
  double elevation_deg = 22;  ///< Above the xy plane (clamped to +-89).
  double distance_mm = 1250;
  Eigen::Vector3d target_mm{440, 40, 0};
  double fov_deg = 40;  ///< Vertical.
};

/// Where a base-frame point lands in a frame of that size seen by that camera (pixels, y
/// down; pixel (i, j) covers [i, i + 1) x [j, j + 1)): the same projection the renderer
/// draws with, for tests and picking. NaN for a point behind the camera; throws RenderError
/// for a camera without a positive distance and a field of view in (0, 180) degrees.
cv::Point2d projectToImage(const Camera& camera, const cv::Size& frame,
                           const Eigen::Vector3d& point_mm);

/// What one frame shows: the arm in pose q_rad, its board, the pen at the tip, the ink.
/// Drawn as: links as cylinders of link_radius_mm between consecutive DH frame origins (d
/// along the previous z, then a along x), joints as cylinders 1.25 times the thicker
/// neighbouring link along their axes, a plinth under joint 1, the board as an 18 mm slab
/// behind its face over board_corner_mm + board_size_mm, the pen (a 5 mm body and a brush
/// cone) along the last link from the tip, min(120 mm, 0.8 of that link) long, and the ink
/// 0.2 mm off the face toward the arm: each point a disc of its width, each segment a quad.
struct Scene {
  const control::Arm* arm = nullptr;
  control::Board board;
  cv::Size2d board_size_mm{400, 300};     ///< Extent of the drawn board from (u, v) = (0, 0)...
  cv::Point2d board_corner_mm{-60, -60};  ///< ...starting here.
  std::vector<double> q_rad;
  double pen_height_mm = 0;  ///< Pen tip off the board (negative: pressed in).
  std::vector<InkStroke> ink;
};

struct RenderParams {
  int width = 640, height = 480;
  int samples = 4;  ///< MSAA samples (1: none); clamped to what the driver offers.
  cv::Scalar background{236, 238, 240};  ///< BGR.
  /// Albedos (BGR) of the parts, shaded by a directional light fixed to the camera (above
  /// its left shoulder) and an ambient term; the ink is drawn flat in its colour.
  struct Palette {
    cv::Scalar board{215, 240, 252};      ///< The board's writing face (paper).
    cv::Scalar board_edge{70, 120, 170};  ///< Its edges and back (wood).
    cv::Scalar link{40, 125, 235};        ///< Links (orange).
    cv::Scalar joint{72, 66, 62};         ///< Joints and the pen holder (dark grey).
    cv::Scalar base{135, 130, 125};       ///< The plinth under joint 1.
    cv::Scalar pen{50, 45, 150};          ///< The pen body (red lacquer).
    cv::Scalar pen_tip{40, 40, 40};       ///< The brush cone at the tip.
    cv::Scalar ink{22, 20, 20};
  } palette;
};

/// Owns an OpenGL ES 3 context on an EGL display (Mesa's surfaceless platform, else the
/// first EGL device that gives one) and a multisampled framebuffer. Not thread-safe: use
/// each renderer from one thread at a time (the server's render worker); renderers on
/// different threads are independent. Each render makes the context current on the calling
/// thread and puts back what was current after. Frames are deterministic: the same scene
/// and camera give the same pixels. The EGL display is left initialised at destruction
/// (EGL displays are per process; terminating one would end other renderers' contexts).
class Renderer {
 public:
  /// Throws RenderError naming what is missing (no EGL display, no GLES 3 context, ...).
  explicit Renderer(const RenderParams& params = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// The frame as CV_8UC3 BGR, params.width x params.height, y down. Throws RenderError
  /// for a scene without an arm or with the wrong number of joint values.
  cv::Mat render(const Scene& scene, const Camera& camera);
  /// "llvmpipe (LLVM 15.0.6, 256 bits)": GL_RENDERER of the context.
  std::string rendererName() const;

  struct Impl;  ///< Opaque.

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace shufa::render
