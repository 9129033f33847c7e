// The 3D view's geometry and camera (gl_scene.hpp): the arm as cylinders between its DH
// frames, joints as wider cylinders along their axes, a plinth, the board as a slab, the pen
// along the last link, the ink as flat quads and discs on the board's face.
#include "render/gl_scene.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace shufa::render::gl {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

struct Color {
  std::uint8_t rgb[3];
  std::uint8_t lit;
};

Color toColor(const cv::Scalar& bgr, bool lit = true) {
  auto channel = [](double value) {
    return static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
  };
  return {{channel(bgr[2]), channel(bgr[1]), channel(bgr[0])},
          static_cast<std::uint8_t>(lit ? 255 : 0)};
}

/// Two unit vectors completing `axis` (unit) to a right-handed basis, chosen the same way
/// every time.
std::pair<Eigen::Vector3d, Eigen::Vector3d> perpendiculars(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d helper =
      std::abs(axis.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d u = helper.cross(axis).normalized();
  return {u, axis.cross(u)};
}

class Builder {
 public:
  explicit Builder(Mesh& mesh) : mesh_(mesh) {}

  std::uint32_t vertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const Color& c) {
    Vertex v{};
    for (int i = 0; i < 3; ++i) {
      v.position[i] = static_cast<float>(p[i]);
      v.normal[i] = static_cast<float>(n[i]);
      v.color[i] = c.rgb[i];
    }
    v.color[3] = c.lit;
    mesh_.vertices.push_back(v);
    return static_cast<std::uint32_t>(mesh_.vertices.size() - 1);
  }

  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    mesh_.indices.insert(mesh_.indices.end(), {a, b, c});
  }
  void quad(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
    triangle(a, b, c);
    triangle(a, c, d);
  }

  /// A flat disc facing `normal`, its rim in the plane of e1 and e2.
  void disc(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, const Eigen::Vector3d& e1,
            const Eigen::Vector3d& e2, double radius, int sides, const Color& c) {
    const std::uint32_t middle = vertex(centre, normal, c);
    const std::uint32_t first = middle + 1;
    for (int k = 0; k < sides; ++k) {
      const double angle = 2 * std::numbers::pi * k / sides;
      vertex(centre + radius * (std::cos(angle) * e1 + std::sin(angle) * e2), normal, c);
    }
    for (int k = 0; k < sides; ++k) triangle(middle, first + k, first + (k + 1) % sides);
  }

  /// A cylinder (or a cone's frustum) from p0 with radius r0 to p1 with radius r1, capped
  /// where the radius is not zero.
  void frustum(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r0, double r1,
               int sides, const Color& c) {
    const Eigen::Vector3d axis = p1 - p0;
    const double length = axis.norm();
    if (length < 1e-9) return;
    const Eigen::Vector3d a = axis / length;
    const auto [u, v] = perpendiculars(a);
    const std::uint32_t first = static_cast<std::uint32_t>(mesh_.vertices.size());
    for (int k = 0; k < sides; ++k) {
      const double angle = 2 * std::numbers::pi * k / sides;
      const Eigen::Vector3d radial = std::cos(angle) * u + std::sin(angle) * v;
      const Eigen::Vector3d normal = (radial * length + a * (r0 - r1)).normalized();
      vertex(p0 + r0 * radial, normal, c);
      vertex(p1 + r1 * radial, normal, c);
    }
    for (int k = 0; k < sides; ++k) {
      const std::uint32_t i0 = first + 2 * k, i1 = first + 2 * ((k + 1) % sides);
      quad(i0, i1, i1 + 1, i0 + 1);
    }
    if (r0 > 0) disc(p0, -a, u, v, r0, sides, c);
    if (r1 > 0) disc(p1, a, u, v, r1, sides, c);
  }

  void cylinder(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r, int sides,
                const Color& c) {
    frustum(p0, p1, r, r, sides, c);
  }

  void sphere(const Eigen::Vector3d& centre, double radius, int sides, const Color& c) {
    const int stacks = std::max(4, sides / 2);
    const std::uint32_t first = static_cast<std::uint32_t>(mesh_.vertices.size());
    for (int i = 0; i <= stacks; ++i) {
      const double polar = std::numbers::pi * i / stacks;
      for (int k = 0; k < sides; ++k) {
        const double angle = 2 * std::numbers::pi * k / sides;
        const Eigen::Vector3d n(std::sin(polar) * std::cos(angle),
                                std::sin(polar) * std::sin(angle), std::cos(polar));
        vertex(centre + radius * n, n, c);
      }
    }
    for (int i = 0; i < stacks; ++i) {
      for (int k = 0; k < sides; ++k) {
        const std::uint32_t a = first + i * sides + k, b = first + i * sides + (k + 1) % sides;
        quad(a, b, b + sides, a + sides);
      }
    }
  }

  /// A box from `corner` along the three edge vectors (right-handed), each face its normal.
  void box(const Eigen::Vector3d& corner, const Eigen::Vector3d& e1, const Eigen::Vector3d& e2,
           const Eigen::Vector3d& e3, const Color& front, const Color& rest) {
    // Front: the face at `corner` spanned by e1, e2, facing -e3.
    auto face = [&](const Eigen::Vector3d& origin, const Eigen::Vector3d& s,
                    const Eigen::Vector3d& t, const Eigen::Vector3d& normal, const Color& c) {
      const std::uint32_t a = vertex(origin, normal, c);
      const std::uint32_t b = vertex(origin + s, normal, c);
      const std::uint32_t d = vertex(origin + s + t, normal, c);
      const std::uint32_t e = vertex(origin + t, normal, c);
      quad(a, b, d, e);
    };
    const Eigen::Vector3d n1 = e1.normalized(), n2 = e2.normalized(), n3 = e3.normalized();
    face(corner, e1, e2, -n3, front);
    face(corner + e3, e1, e2, n3, rest);
    face(corner, e1, e3, -n2, rest);
    face(corner + e2, e1, e3, n2, rest);
    face(corner, e2, e3, -n1, rest);
    face(corner + e1, e2, e3, n1, rest);
  }

 private:
  Mesh& mesh_;
};

double linkRadius(const control::Arm& arm, int joint) {
  return arm.joints[static_cast<std::size_t>(joint)].link_radius_mm;
}

/// The radius of joint i's body: wider than the links on either side of it.
double jointRadius(const control::Arm& arm, int joint, const Look& look) {
  double r = linkRadius(arm, joint);
  if (joint > 0) r = std::max(r, linkRadius(arm, joint - 1));
  return look.joint_scale * r;
}

}  // namespace

PenPlacement penPlacement(const control::Arm& arm, const std::vector<Eigen::Isometry3d>& frames,
                          const Look& look) {
  const control::Joint& last = arm.joints.back();
  const Eigen::Isometry3d& tool = frames.back();
  const Eigen::Isometry3d& before = frames[frames.size() - 2];
  PenPlacement pen;
  pen.tip_mm = tool.translation();
  // Along the last link's last stretch: its a (the tool's x axis), else its d (the
  // previous z axis), else straight back along the tool's x axis.
  double stretch_mm = 0;
  if (std::abs(last.a_mm) > 1e-9) {
    pen.direction = tool.rotation().col(0) * (last.a_mm > 0 ? 1.0 : -1.0);
    stretch_mm = std::abs(last.a_mm);
  } else if (std::abs(last.d_mm) > 1e-9) {
    pen.direction = before.rotation().col(2) * (last.d_mm > 0 ? 1.0 : -1.0);
    stretch_mm = std::abs(last.d_mm);
  } else {
    pen.direction = tool.rotation().col(0);
  }
  const double length = stretch_mm > 0
                            ? std::min(look.pen_length_mm, look.pen_max_share * stretch_mm)
                            : look.pen_length_mm;
  pen.holder_mm = pen.tip_mm - pen.direction * length;
  return pen;
}

Mesh buildMesh(const Scene& scene, const RenderParams::Palette& palette, const Look& look) {
  if (scene.arm == nullptr) throw RenderError("render: the scene has no arm");
  const control::Arm& arm = *scene.arm;
  if (arm.joints.empty()) throw RenderError("render: arm " + arm.name + " has no joints");
  if (scene.q_rad.size() != arm.joints.size()) {
    throw RenderError("render: arm " + arm.name + " has " + std::to_string(arm.joints.size()) +
                      " joints, the scene gives " + std::to_string(scene.q_rad.size()) + " values");
  }
  Mesh mesh;
  Builder build(mesh);
  const std::vector<Eigen::Isometry3d> frames = control::jointFrames(arm, scene.q_rad);
  const int n = static_cast<int>(arm.joints.size());
  const int sides = std::max(6, look.sides);

  // Plinth under joint 1, along -z0.
  {
    const Eigen::Vector3d z0 = frames[0].rotation().col(2);
    const Eigen::Vector3d top = frames[0].translation() - z0 * jointRadius(arm, 0, look);
    build.cylinder(top, top - z0 * look.base_height_mm, look.base_radius_scale * linkRadius(arm, 0),
                   sides, toColor(palette.base));
  }
  // Joints along their axes (joint i turns about z of frame i), links between the frames'
  // origins: d along z of frame i, then a along x of frame i + 1.
  const PenPlacement pen = penPlacement(arm, frames, look);
  const Color link_color = toColor(palette.link), joint_color = toColor(palette.joint);
  for (int i = 0; i < n; ++i) {
    const Eigen::Isometry3d& from = frames[static_cast<std::size_t>(i)];
    const Eigen::Isometry3d& to = frames[static_cast<std::size_t>(i) + 1];
    const Eigen::Vector3d z = from.rotation().col(2);
    const double rj = jointRadius(arm, i, look);
    build.cylinder(from.translation() - z * rj, from.translation() + z * rj, rj, sides,
                   joint_color);
    const double r = linkRadius(arm, i);
    const control::Joint& joint = arm.joints[static_cast<std::size_t>(i)];
    const Eigen::Vector3d elbow = from.translation() + z * joint.d_mm;
    const bool last = i == n - 1;
    const bool has_a = std::abs(joint.a_mm) > 1e-9, has_d = std::abs(joint.d_mm) > 1e-9;
    // The last link stops where the pen leaves it.
    if (has_d)
      build.cylinder(from.translation(), last && !has_a ? pen.holder_mm : elbow, r, sides,
                     link_color);
    if (has_d && has_a) build.sphere(elbow, r, sides, link_color);
    if (has_a) build.cylinder(elbow, last ? pen.holder_mm : to.translation(), r, sides, link_color);
  }
  // The pen: a collar where it leaves the last link, the body, the brush cone to the tip;
  // pressed into the board (pen_height_mm < 0), the cone ends at the board's face, splayed.
  {
    const double r_last = linkRadius(arm, n - 1);
    const double collar = std::max(8.0, 0.6 * r_last);
    build.cylinder(pen.holder_mm - pen.direction * collar, pen.holder_mm + pen.direction * collar,
                   std::max(1.15 * r_last, 1.8 * look.pen_radius_mm), sides, joint_color);
    const double length = (pen.tip_mm - pen.holder_mm).norm();
    const double cone = std::min(look.pen_tip_length_mm, 0.5 * length);
    const Eigen::Vector3d cone_start = pen.tip_mm - pen.direction * cone;
    build.cylinder(pen.holder_mm, cone_start, look.pen_radius_mm, sides / 2, toColor(palette.pen));
    Eigen::Vector3d cone_end = pen.tip_mm;
    double end_radius = look.pen_tip_radius_mm;
    const double pressed_mm = std::max(0.0, -scene.pen_height_mm);
    const double facing = pen.direction.dot(scene.board.intoBoard());
    if (pressed_mm > 0 && facing > 0.3) {
      const double back = std::min(pressed_mm / facing, 0.9 * cone);
      cone_end = pen.tip_mm - pen.direction * back;
      end_radius = std::min(look.pen_radius_mm, look.pen_tip_radius_mm + 0.5 * pressed_mm);
    }
    build.frustum(cone_start, cone_end, look.pen_radius_mm, end_radius, sides / 2,
                  toColor(palette.pen_tip));
  }
  // The board: a slab whose face toward the arm is the writing surface.
  {
    const control::Board& board = scene.board;
    const Eigen::Vector3d into = board.intoBoard();
    const Eigen::Vector3d corner = board.pointAt(scene.board_corner_mm, 0);
    build.box(corner, board.right.normalized() * scene.board_size_mm.width,
              board.down.normalized() * scene.board_size_mm.height, into * look.board_thickness_mm,
              toColor(palette.board), toColor(palette.board_edge));
  }
  mesh.solid_indices = mesh.indices.size();

  // Ink: each point a disc of its width, each segment a quad between its ends' widths,
  // flat, just above the face.
  {
    const control::Board& board = scene.board;
    const Eigen::Vector3d normal = -board.intoBoard();
    const Eigen::Vector3d e1 = board.right.normalized(), e2 = board.down.normalized();
    const Color ink = toColor(palette.ink, false);
    const int ink_sides = std::max(6, look.ink_sides);
    for (const InkStroke& stroke : scene.ink) {
      const auto& points = stroke.points_mm;
      auto width = [&](std::size_t i) {
        const double w = stroke.width_mm.empty()      ? 1.0
                         : i < stroke.width_mm.size() ? stroke.width_mm[i]
                                                      : stroke.width_mm.back();
        return std::max(w, 0.05);
      };
      for (std::size_t i = 0; i < points.size(); ++i) {
        build.disc(board.pointAt(points[i], look.ink_lift_mm), normal, e1, e2, width(i) / 2,
                   ink_sides, ink);
      }
      for (std::size_t i = 0; i + 1 < points.size(); ++i) {
        const cv::Point2d d = points[i + 1] - points[i];
        const double length = std::hypot(d.x, d.y);
        if (length < 1e-9) continue;
        const cv::Point2d across(-d.y / length, d.x / length);
        const double h0 = width(i) / 2, h1 = width(i + 1) / 2;
        const std::uint32_t a =
            build.vertex(board.pointAt(points[i] + across * h0, look.ink_lift_mm), normal, ink);
        const std::uint32_t b =
            build.vertex(board.pointAt(points[i + 1] + across * h1, look.ink_lift_mm), normal, ink);
        const std::uint32_t c =
            build.vertex(board.pointAt(points[i + 1] - across * h1, look.ink_lift_mm), normal, ink);
        const std::uint32_t e =
            build.vertex(board.pointAt(points[i] - across * h0, look.ink_lift_mm), normal, ink);
        build.quad(a, b, c, e);
      }
    }
  }
  return mesh;
}

Eigen::Vector3d eyePosition(const Camera& camera) {
  const double azimuth = camera.azimuth_deg * kDeg;
  const double elevation = std::clamp(camera.elevation_deg, -89.0, 89.0) * kDeg;
  return camera.target_mm +
         camera.distance_mm * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth),
                                              std::sin(elevation));
}

namespace {

/// The camera's right, up and backward (toward the eye) unit vectors.
void cameraBasis(const Camera& camera, Eigen::Vector3d& right, Eigen::Vector3d& up,
                 Eigen::Vector3d& back) {
  back = (eyePosition(camera) - camera.target_mm).normalized();
  right = Eigen::Vector3d::UnitZ().cross(back).normalized();
  up = back.cross(right);
}

}  // namespace

Eigen::Matrix4d viewProjection(const Camera& camera, const cv::Size& frame) {
  if (!(camera.distance_mm > 0) || !(camera.fov_deg > 0 && camera.fov_deg < 180) ||
      frame.width <= 0 || frame.height <= 0) {
    throw RenderError(
        "render: a camera needs a distance > 0, a field of view in (0, 180) "
        "degrees and a frame of positive size");
  }
  Eigen::Vector3d right, up, back;
  cameraBasis(camera, right, up, back);
  const Eigen::Vector3d eye = eyePosition(camera);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = right.transpose();
  view.block<1, 3>(1, 0) = up.transpose();
  view.block<1, 3>(2, 0) = back.transpose();
  view(0, 3) = -right.dot(eye);
  view(1, 3) = -up.dot(eye);
  view(2, 3) = -back.dot(eye);
  // Near and far planes from the distance: the scene is a few metres at most.
  const double near_mm = std::max(1.0, 0.02 * camera.distance_mm);
  const double far_mm = camera.distance_mm + 8000;
  const double f = 1 / std::tan(camera.fov_deg * kDeg / 2);
  const double aspect = static_cast<double>(frame.width) / frame.height;
  Eigen::Matrix4d projection = Eigen::Matrix4d::Zero();
  projection(0, 0) = f / aspect;
  projection(1, 1) = f;
  projection(2, 2) = (far_mm + near_mm) / (near_mm - far_mm);
  projection(2, 3) = 2 * far_mm * near_mm / (near_mm - far_mm);
  projection(3, 2) = -1;
  return projection * view;
}

Lighting lighting(const Camera& camera) {
  Eigen::Vector3d right, up, back;
  cameraBasis(camera, right, up, back);
  Lighting light;
  light.key = (-0.6 * right + 0.45 * up + 0.66 * back).normalized();
  light.fill = back;
  return light;
}

}  // namespace shufa::render::gl
