// The 3D view's geometry and camera, without OpenGL (internal to engine/render): the scene
// as one indexed triangle list in the base frame (mm), the camera as a view-projection
// matrix shared by the renderer and projectToImage, and the light fixed to the camera.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

#include "render/render.hpp"

namespace shufa::render::gl {

/// One vertex as the shaders read it: position (mm), unit normal, colour RGB and in alpha
/// how much the light shades it (255: lit, 0: drawn flat in its colour, the ink).
struct Vertex {
  float position[3];
  float normal[3];
  std::uint8_t color[4];
};
static_assert(sizeof(Vertex) == 28);

/// Triangles; `solid_indices` first (arm, board, pen: depth-tested), then the ink (drawn
/// with a polygon offset toward the camera on top of the board's surface).
struct Mesh {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;
  std::size_t solid_indices = 0;
};

/// Sizes of the drawn parts that the scene does not give (mm).
struct Look {
  double board_thickness_mm = 18;
  double ink_lift_mm = 0.2;    ///< Ink above the board surface, toward the arm.
  double pen_length_mm = 120;  ///< From the tip back along the last link...
  double pen_max_share = 0.8;  ///< ...at most this share of the last link.
  double pen_radius_mm = 5;
  double pen_tip_length_mm = 18;  ///< The brush: a cone ending at the tip.
  double pen_tip_radius_mm = 0.8;
  double joint_scale = 1.25;       ///< Joint radius over the thicker neighbouring link's.
  double base_height_mm = 120;     ///< The plinth under joint 1.
  double base_radius_scale = 2.2;  ///< Of the first link's radius.
  int sides = 32;                  ///< Of links, joints and the plinth.
  int ink_sides = 16;              ///< Of each ink footprint disc.
};

/// The pen as drawn: from `holder_mm` (where it leaves the last link) to `tip_mm` (the
/// tool frame's origin, the tip the planner places), along the last link's last stretch
/// (its a, along the tool's x axis; else its d), min(pen_length_mm, pen_max_share of that
/// stretch) long. The last link is drawn up to the holder.
struct PenPlacement {
  Eigen::Vector3d tip_mm, holder_mm, direction;  ///< direction: unit, holder -> tip.
};
PenPlacement penPlacement(const control::Arm& arm, const std::vector<Eigen::Isometry3d>& frames,
                          const Look& look);

/// The whole scene (arm in scene.q_rad, plinth, board, pen, ink). Throws RenderError for a
/// scene without an arm or with the wrong number of joint values.
Mesh buildMesh(const Scene& scene, const RenderParams::Palette& palette, const Look& look = {});

/// Where the camera is (base frame, mm).
Eigen::Vector3d eyePosition(const Camera& camera);
/// Clip from base-frame coordinates (OpenGL conventions: right-handed view, depth -1..1).
Eigen::Matrix4d viewProjection(const Camera& camera, const cv::Size& frame);
/// The light, fixed to the camera so that every orbit is lit from the front: unit vectors
/// toward a key light above and to the left of the camera and toward a fill at the camera
/// (base frame); a surface's shade is ambient + key_weight max(n.key, 0) + fill_weight
/// max(n.fill, 0), at most 1.
struct Lighting {
  Eigen::Vector3d key, fill;
  double ambient = 0.3, key_weight = 0.55, fill_weight = 0.25;
};
Lighting lighting(const Camera& camera);

}  // namespace shufa::render::gl
