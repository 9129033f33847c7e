// 3D preview benchmark: frames per second of the off-screen renderer (EGL + GLES 3,
// llvmpipe without a GPU) at 640 x 480 with 4x MSAA, the paper arm writing over ~400 ink
// segments, its pose changing every frame and the camera orbiting; then the latency of one
// frame right after a camera change (mean, p95). Also the same loop without MSAA and the
// CPU time of building the frame's triangles, for scale.
// usage: shufa-bench-render [--seconds S] [--width W] [--height H] [--samples N] [--out FILE]
//        [--frame FILE.png] (the first frame, to look at)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <numbers>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "codec/codec.hpp"
#include "control/kinematics.hpp"
#include "render/gl_scene.hpp"
#include "render/render.hpp"

namespace {

using namespace shufa;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const auto index = static_cast<std::size_t>(std::ceil(p * values.size())) - 1;
  return values[std::min(index, values.size() - 1)];
}

double mean(const std::vector<double>& values) {
  double sum = 0;
  for (const double v : values) sum += v;
  return values.empty() ? 0 : sum / values.size();
}

/// Eight characters' worth of ink: 40 strokes of 10 segments each (400 segments), curved,
/// their width swelling and thinning, in a row of 80 mm cells.
std::vector<render::InkStroke> benchInk() {
  std::vector<render::InkStroke> ink;
  for (int character = 0; character < 8; ++character) {
    const cv::Point2d cell(character * 40.0 - 20, 20 + (character % 2) * 90.0);
    for (int stroke = 0; stroke < 5; ++stroke) {
      render::InkStroke s;
      s.character = character;
      s.stroke = stroke;
      for (int i = 0; i <= 10; ++i) {
        const double t = i / 10.0;
        const double angle = (character * 5 + stroke) * 0.7;
        s.points_mm.push_back(cell + cv::Point2d(8 + 50 * t * std::cos(angle) + 5 * stroke,
                                                 8 + 50 * t * std::sin(angle) * 0.5 + 10 * stroke +
                                                     4 * std::sin(6 * t)));
        s.width_mm.push_back(1.5 + 4 * std::sin(std::numbers::pi * t));
      }
      ink.push_back(s);
    }
  }
  return ink;
}

/// Joint values along the ink, the pen pressed 1 mm, one per frame, cycling.
std::vector<std::vector<double>> benchPoses(const control::Arm& arm, const control::Board& board,
                                            const std::vector<render::InkStroke>& ink) {
  std::vector<std::vector<double>> poses;
  std::vector<double> near = arm.home_rad;
  for (const auto& stroke : ink) {
    for (const auto& point : stroke.points_mm) {
      const auto q =
          control::inverseKinematics(arm, board.pointAt(point, -1), board.intoBoard(), near);
      if (!q) continue;
      poses.push_back(*q);
      near = *q;
    }
  }
  if (poses.empty()) poses.push_back(arm.home_rad);
  return poses;
}

render::Camera orbit(int frame) {
  render::Camera camera;
  camera.azimuth_deg += 25 * std::sin(frame * 0.05);
  camera.elevation_deg += 8 * std::sin(frame * 0.031);
  return camera;
}

struct Loop {
  int frames = 0;
  double seconds = 0;
  std::vector<double> frame_ms;
};

Loop renderLoop(render::Renderer& renderer, render::Scene scene,
                const std::vector<std::vector<double>>& poses, double seconds) {
  Loop loop;
  const auto start = Clock::now();
  while (secondsSince(start) < seconds) {
    scene.q_rad = poses[static_cast<std::size_t>(loop.frames) % poses.size()];
    const auto t0 = Clock::now();
    const cv::Mat frame = renderer.render(scene, orbit(loop.frames));
    loop.frame_ms.push_back(1000 * secondsSince(t0));
    if (frame.empty()) break;
    ++loop.frames;
  }
  loop.seconds = secondsSince(start);
  return loop;
}

nlohmann::json loopJson(const Loop& loop) {
  return {{"frames", loop.frames},
          {"seconds", loop.seconds},
          {"fps", loop.frames / loop.seconds},
          {"frame_ms_mean", mean(loop.frame_ms)},
          {"frame_ms_p50", percentile(loop.frame_ms, 0.5)},
          {"frame_ms_p95", percentile(loop.frame_ms, 0.95)}};
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5;
  std::string out_path, frame_path;
  render::RenderParams params;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string arg = argv[i];
    if (arg == "--seconds")
      seconds = std::stod(argv[i + 1]);
    else if (arg == "--width")
      params.width = std::stoi(argv[i + 1]);
    else if (arg == "--height")
      params.height = std::stoi(argv[i + 1]);
    else if (arg == "--samples")
      params.samples = std::stoi(argv[i + 1]);
    else if (arg == "--out")
      out_path = argv[i + 1];
    else if (arg == "--frame")
      frame_path = argv[i + 1];
  }
  const control::Arm arm = control::readArm(control::defaultArmPath());
  render::Scene scene;
  scene.arm = &arm;
  scene.ink = benchInk();
  scene.pen_height_mm = -1;
  std::size_t segments = 0;
  for (const auto& stroke : scene.ink) segments += stroke.points_mm.size() - 1;
  const auto poses = benchPoses(arm, scene.board, scene.ink);
  scene.q_rad = poses.front();

  const auto start_context = Clock::now();
  render::Renderer renderer(params);
  const double context_ms = 1000 * secondsSince(start_context);
  // Warm up (llvmpipe compiles its shader variants at the first draw).
  const cv::Mat first = renderer.render(scene, render::Camera{});
  if (!frame_path.empty()) codec::writePng(frame_path, first);

  const Loop main_loop = renderLoop(renderer, scene, poses, seconds);

  // One frame right after the camera moves, the scene unchanged.
  std::vector<double> latency_ms;
  for (int i = 0; i < 100; ++i) {
    const auto t0 = Clock::now();
    renderer.render(scene, orbit(1000 + 7 * i));
    latency_ms.push_back(1000 * secondsSince(t0));
  }

  // The CPU share: building the frame's triangles alone.
  std::vector<double> mesh_ms;
  std::size_t vertices = 0, triangles = 0;
  for (int i = 0; i < 100; ++i) {
    scene.q_rad = poses[static_cast<std::size_t>(i) % poses.size()];
    const auto t0 = Clock::now();
    const render::gl::Mesh mesh = render::gl::buildMesh(scene, params.palette);
    mesh_ms.push_back(1000 * secondsSince(t0));
    vertices = mesh.vertices.size();
    triangles = mesh.indices.size() / 3;
  }

  render::RenderParams no_msaa = params;
  no_msaa.samples = 1;
  render::Renderer plain(no_msaa);
  plain.render(scene, render::Camera{});
  const Loop plain_loop = renderLoop(plain, scene, poses, std::min(seconds, 2.0));

  nlohmann::json report = {
      {"renderer", renderer.rendererName()},
      {"hardware_threads", std::thread::hardware_concurrency()},
      {"width", params.width},
      {"height", params.height},
      {"samples", params.samples},
      {"ink_strokes", scene.ink.size()},
      {"ink_segments", segments},
      {"poses", poses.size()},
      {"vertices", vertices},
      {"triangles", triangles},
      {"context_ms", context_ms},
      {"orbit_and_pose", loopJson(main_loop)},
      {"after_camera_change_ms",
       {{"frames", latency_ms.size()},
        {"mean", mean(latency_ms)},
        {"p95", percentile(latency_ms, 0.95)}}},
      {"mesh_build_ms", {{"mean", mean(mesh_ms)}, {"p95", percentile(mesh_ms, 0.95)}}},
      {"no_msaa", loopJson(plain_loop)}};
  const std::string text = report.dump(1);
  std::cout << text << "\n";
  if (!out_path.empty()) std::ofstream(out_path) << text << "\n";
  return 0;
}
