// The 3D view: the paper arm at home in front of the default board, rendered off
// screen through EGL and checked pixel by pixel where projectToImage says each part lands;
// determinism, frame sizes, two renderers on two threads, and the error without EGL.
#include "render/render.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

extern char** environ;

namespace shufa::render {
namespace {

const control::Arm& paperArm() {
  static const control::Arm arm =
      control::readArm(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json");
  return arm;
}

/// The paper arm at home, the default board, one straight 3 mm stroke.
Scene homeScene() {
  Scene scene;
  scene.arm = &paperArm();
  scene.q_rad = paperArm().home_rad;
  InkStroke stroke;
  stroke.points_mm = {{10, 40}, {70, 40}};
  stroke.width_mm = {3, 3};
  scene.ink.push_back(stroke);
  return scene;
}

/// Whether `pixel` is `albedo` shaded by some factor in [0.3, 1.05] (the light and the
/// ambient change brightness, not hue).
bool shadeOf(const cv::Vec3b& pixel, const cv::Scalar& albedo) {
  const cv::Vec3d p(pixel[0], pixel[1], pixel[2]), a(albedo[0], albedo[1], albedo[2]);
  const double scale = p.dot(a) / a.dot(a);
  return scale >= 0.3 && scale <= 1.05 && cv::norm(p - scale * a) <= 6 + 0.03 * cv::norm(p);
}

bool isBackground(const cv::Vec3b& pixel, const RenderParams& params) {
  return cv::norm(cv::Vec3d(pixel[0], pixel[1], pixel[2]) -
                  cv::Vec3d(params.background[0], params.background[1], params.background[2])) < 1;
}

bool isDark(const cv::Vec3b& pixel) { return pixel[0] < 60 && pixel[1] < 60 && pixel[2] < 60; }

std::string describe(const cv::Vec3b& pixel) {
  std::ostringstream out;
  out << "BGR (" << int(pixel[0]) << ", " << int(pixel[1]) << ", " << int(pixel[2]) << ")";
  return out.str();
}

/// The pixel where a base-frame point lands; fails the test when it is off the frame.
cv::Vec3b pixelAt(const cv::Mat& frame, const Camera& camera, const Eigen::Vector3d& point_mm) {
  const cv::Point2d at = projectToImage(camera, frame.size(), point_mm);
  const int x = static_cast<int>(std::floor(at.x)), y = static_cast<int>(std::floor(at.y));
  EXPECT_TRUE(x >= 0 && y >= 0 && x < frame.cols && y < frame.rows)
      << "(" << point_mm.transpose() << ") projects off the frame to " << at;
  return frame.at<cv::Vec3b>(std::clamp(y, 0, frame.rows - 1), std::clamp(x, 0, frame.cols - 1));
}

/// A camera close to the stroke, looking at the board from the arm's side.
Camera inkCamera(const Scene& scene) {
  Camera camera;
  camera.azimuth_deg = 200;
  camera.elevation_deg = 15;
  camera.distance_mm = 250;
  camera.target_mm = scene.board.pointAt({40, 40}, 0);
  return camera;
}

class Render : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { renderer_ = new Renderer(params_); }
  static void TearDownTestSuite() {
    delete renderer_;
    renderer_ = nullptr;
  }
  static inline RenderParams params_;
  static inline Renderer* renderer_ = nullptr;
};

TEST_F(Render, NamesItsRenderer) {
  EXPECT_FALSE(renderer_->rendererName().empty());
  std::cout << "renderer: " << renderer_->rendererName() << "\n";
}

TEST_F(Render, FrameHasTheParamsSizeAndType) {
  const cv::Mat frame = renderer_->render(homeScene(), Camera{});
  EXPECT_EQ(frame.type(), CV_8UC3);
  EXPECT_EQ(frame.cols, 640);
  EXPECT_EQ(frame.rows, 480);

  RenderParams small;
  small.width = 320;
  small.height = 240;
  small.samples = 1;
  Renderer renderer(small);
  const cv::Mat half = renderer.render(homeScene(), Camera{});
  EXPECT_EQ(half.type(), CV_8UC3);
  EXPECT_EQ(half.cols, 320);
  EXPECT_EQ(half.rows, 240);
  // The same projection at the smaller size: the board's centre still shows the board.
  const Scene scene = homeScene();
  const cv::Vec3b centre = pixelAt(half, Camera{}, scene.board.pointAt({140, 90}, 0));
  EXPECT_TRUE(shadeOf(centre, small.palette.board)) << describe(centre);
}

TEST_F(Render, BoardCentreShowsTheBoard) {
  const Scene scene = homeScene();
  const Camera camera;
  const cv::Mat frame = renderer_->render(scene, camera);
  // The drawn board spans u -60..340, v -60..240; its centre is clear of the arm and the ink.
  const cv::Vec3b centre = pixelAt(frame, camera, scene.board.pointAt({140, 90}, 0));
  EXPECT_TRUE(shadeOf(centre, params_.palette.board)) << describe(centre);
  EXPECT_FALSE(isBackground(centre, params_)) << describe(centre);
  EXPECT_FALSE(shadeOf(centre, params_.palette.link)) << describe(centre);
  // Its corners too, just inside.
  for (const cv::Point2d& corner : {cv::Point2d(-50, -50), cv::Point2d(330, -50),
                                    cv::Point2d(-50, 230), cv::Point2d(330, 230)}) {
    const cv::Vec3b pixel = pixelAt(frame, camera, scene.board.pointAt(corner, 0));
    EXPECT_TRUE(shadeOf(pixel, params_.palette.board)) << corner << ": " << describe(pixel);
  }
  // Beyond its edge, background.
  const cv::Vec3b outside = pixelAt(frame, camera, scene.board.pointAt({400, 90}, 0));
  EXPECT_TRUE(isBackground(outside, params_)) << describe(outside);
}

/// Checks the centreline of every link (fractions from its joint to the next) and of the pen.
void expectLinksAndPen(const cv::Mat& frame, const Camera& camera, const Scene& scene,
                       const std::vector<std::vector<double>>& link_fractions,
                       const std::vector<double>& pen_fractions, const RenderParams& params) {
  const auto frames = control::jointFrames(*scene.arm, scene.q_rad);
  for (std::size_t i = 0; i < link_fractions.size(); ++i) {
    const Eigen::Vector3d from = frames[i].translation(), to = frames[i + 1].translation();
    for (const double f : link_fractions[i]) {
      const cv::Vec3b pixel = pixelAt(frame, camera, from + f * (to - from));
      EXPECT_TRUE(shadeOf(pixel, params.palette.link))
          << "link " << i + 1 << " at " << f << ": " << describe(pixel);
      EXPECT_FALSE(isBackground(pixel, params)) << describe(pixel);
      EXPECT_FALSE(shadeOf(pixel, params.palette.board)) << describe(pixel);
    }
  }
  const Eigen::Vector3d tip = frames.back().translation(),
                        wrist = frames[frames.size() - 2].translation();
  for (const double f : pen_fractions) {
    const cv::Vec3b pixel = pixelAt(frame, camera, wrist + f * (tip - wrist));
    EXPECT_TRUE(shadeOf(pixel, params.palette.pen)) << "pen at " << f << ": " << describe(pixel);
  }
}

TEST_F(Render, LinksAreArmColouredAlongTheirMiddle) {
  const Scene scene = homeScene();
  // The last link (175 mm) runs from joint 4 to the pen's holder, 120 mm before the tip; the
  // pen follows the holder's collar. From the default camera joint 4 hides most of it.
  expectLinksAndPen(
      renderer_->render(scene, Camera{}), Camera{}, scene,
      {{0.4, 0.5, 0.6}, {0.2, 0.35, 0.5, 0.65, 0.8}, {0.2, 0.35, 0.5, 0.65, 0.8}, {0.3}},
      {0.55, 0.7, 0.85}, params_);
  // From the side (the arm's plane faces the camera), all of every link between joints.
  Camera side;
  side.azimuth_deg = 270;
  side.elevation_deg = 5;
  side.distance_mm = 1400;
  side.target_mm = {450, 0, 120};
  expectLinksAndPen(
      renderer_->render(scene, side), side, scene,
      {{0.35, 0.5, 0.65}, {0.15, 0.3, 0.5, 0.7, 0.85}, {0.15, 0.3, 0.5, 0.7, 0.85}, {0.18, 0.24}},
      {0.45, 0.6, 0.75, 0.85}, params_);
}

TEST_F(Render, InkCoversItsBandAndNoMore) {
  const Scene scene = homeScene();
  const Camera camera = inkCamera(scene);
  const cv::Mat frame = renderer_->render(scene, camera);
  auto at = [&](double u, double v) {
    return pixelAt(frame, camera, scene.board.pointAt({u, v}, 0));
  };
  // The stroke runs (10, 40) -> (70, 40), 3 mm wide: dark within 1.5 mm of its axis and of
  // its ends (round), board beyond.
  for (const cv::Point2d& inside :
       {cv::Point2d(40, 40), cv::Point2d(20, 40.8), cv::Point2d(60, 39.2), cv::Point2d(70.8, 40),
        cv::Point2d(9.2, 40)}) {
    const cv::Vec3b pixel = at(inside.x, inside.y);
    EXPECT_TRUE(isDark(pixel)) << inside << ": " << describe(pixel);
  }
  for (const cv::Point2d& outside :
       {cv::Point2d(40, 30), cv::Point2d(40, 50), cv::Point2d(40, 42.8), cv::Point2d(40, 37.2),
        cv::Point2d(73, 40), cv::Point2d(7, 40), cv::Point2d(70, 42.5)}) {
    const cv::Vec3b pixel = at(outside.x, outside.y);
    EXPECT_TRUE(shadeOf(pixel, params_.palette.board)) << outside << ": " << describe(pixel);
  }
  // From the default camera the ink's middle is still darker than the board around it.
  const Camera far;
  const cv::Mat overview = renderer_->render(scene, far);
  const cv::Vec3b middle = pixelAt(overview, far, scene.board.pointAt({40, 40}, 0));
  const cv::Vec3b beside = pixelAt(overview, far, scene.board.pointAt({40, 50}, 0));
  EXPECT_LT(middle[1] + 40, beside[1]) << describe(middle) << " vs " << describe(beside);
}

TEST_F(Render, CornersAreBackground) {
  const cv::Mat frame = renderer_->render(homeScene(), Camera{});
  for (const cv::Point& corner :
       {cv::Point(0, 0), cv::Point(frame.cols - 1, 0), cv::Point(frame.cols - 1, frame.rows - 1),
        cv::Point(0, frame.rows - 1)}) {
    const cv::Vec3b pixel = frame.at<cv::Vec3b>(corner);
    EXPECT_TRUE(isBackground(pixel, params_)) << corner << ": " << describe(pixel);
  }
  RenderParams blue;
  blue.width = 64;
  blue.height = 48;
  blue.background = {200, 30, 10};
  const cv::Mat tiny = Renderer(blue).render(homeScene(), Camera{});
  EXPECT_TRUE(isBackground(tiny.at<cv::Vec3b>(0, 0), blue)) << describe(tiny.at<cv::Vec3b>(0, 0));
}

TEST_F(Render, SameSceneSamePixels) {
  const Scene scene = homeScene();
  const cv::Mat first = renderer_->render(scene, Camera{});
  // Something else in between leaves nothing behind.
  Scene other = scene;
  other.q_rad = {0.3, -0.2, 0.4, 0.1};
  other.ink.clear();
  Camera orbit;
  orbit.azimuth_deg = 100;
  const cv::Mat different = renderer_->render(other, orbit);
  const cv::Mat second = renderer_->render(scene, Camera{});
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(cv::norm(first, second, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(first, different, cv::NORM_INF), 0);
  // Another renderer gives the same frame.
  Renderer again(params_);
  EXPECT_EQ(cv::norm(first, again.render(scene, Camera{}), cv::NORM_INF), 0);
}

TEST_F(Render, PoseMovesTheArm) {
  Scene scene = homeScene();
  const Camera camera;
  // The tip pressed onto the board at (40, 40): the pen's brush lands where the ink is.
  const auto q = control::inverseKinematics(paperArm(), scene.board.pointAt({40, 40}, -1),
                                            scene.board.intoBoard(), scene.q_rad);
  ASSERT_TRUE(q.has_value());
  const cv::Vec3b before =
      pixelAt(renderer_->render(scene, camera), camera, scene.board.pointAt({40, 40}, 60));
  scene.q_rad = *q;
  scene.pen_height_mm = -1;
  const cv::Mat frame = renderer_->render(scene, camera);
  const auto frames = control::jointFrames(paperArm(), scene.q_rad);
  const cv::Vec3b pen = pixelAt(frame, camera, scene.board.pointAt({40, 40}, 60));
  EXPECT_TRUE(shadeOf(pen, params_.palette.pen)) << describe(pen);
  EXPECT_FALSE(shadeOf(before, params_.palette.pen)) << describe(before);
  const cv::Vec3b link =
      pixelAt(frame, camera, 0.5 * (frames[1].translation() + frames[2].translation()));
  EXPECT_TRUE(shadeOf(link, params_.palette.link)) << describe(link);
}

TEST_F(Render, RejectsAnIncompleteScene) {
  Scene scene = homeScene();
  scene.q_rad.pop_back();
  EXPECT_THROW(renderer_->render(scene, Camera{}), RenderError);
  scene.arm = nullptr;
  EXPECT_THROW(renderer_->render(scene, Camera{}), RenderError);
  Camera bad;
  bad.distance_mm = 0;
  EXPECT_THROW(renderer_->render(homeScene(), bad), RenderError);
}

TEST_F(Render, TwoRenderersOnTwoThreads) {
  const Scene scene = homeScene();
  Camera orbit;
  orbit.azimuth_deg = 250;
  const cv::Mat expected_a = renderer_->render(scene, Camera{});
  const cv::Mat expected_b = renderer_->render(scene, orbit);
  Renderer made_here(params_);  // Made on this thread, used on another.
  bool same_a = true, same_b = true;
  std::string error;
  std::thread a([&] {
    try {
      for (int i = 0; i < 8; ++i)
        same_a =
            same_a && cv::norm(made_here.render(scene, Camera{}), expected_a, cv::NORM_INF) == 0;
    } catch (const std::exception& e) {
      error = e.what();
      same_a = false;
    }
  });
  std::thread b([&] {
    try {
      Renderer own(params_);
      for (int i = 0; i < 8; ++i)
        same_b = same_b && cv::norm(own.render(scene, orbit), expected_b, cv::NORM_INF) == 0;
    } catch (const std::exception& e) {
      error = e.what();
      same_b = false;
    }
  });
  a.join();
  b.join();
  EXPECT_TRUE(same_a) << error;
  EXPECT_TRUE(same_b) << error;
  // And the first renderer still works on this thread.
  EXPECT_EQ(cv::norm(renderer_->render(scene, Camera{}), expected_a, cv::NORM_INF), 0);
}

// Without EGL: glvnd reads its vendors (Mesa's 50_mesa.json) once per process, so the test
// runs itself in a child whose environment points glvnd at no vendor.
constexpr const char* kChildEnv = "SHUFA_RENDER_NO_EGL_CHILD";

TEST(RenderNoEgl, ChildConstructsARenderer) {
  const char* out_path = std::getenv(kChildEnv);
  if (out_path == nullptr) GTEST_SKIP() << "runs as the child of RenderNoEgl.ThrowsNamingEgl";
  std::ofstream out(out_path);
  try {
    Renderer renderer;
    out << "constructed: " << renderer.rendererName();
  } catch (const RenderError& e) {
    out << "RenderError: " << e.what();
  }
}

TEST(RenderNoEgl, ThrowsNamingEgl) {
  const std::string out_path = (std::filesystem::temp_directory_path() /
                                ("shufa-no-egl-" + std::to_string(getpid()) + ".txt"))
                                   .string();
  std::filesystem::remove(out_path);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    if (entry.rfind("__EGL_VENDOR_LIBRARY_FILENAMES=", 0) == 0 ||
        entry.rfind("__EGL_VENDOR_LIBRARY_DIRS=", 0) == 0 || entry.rfind(kChildEnv, 0) == 0)
      continue;
    env_strings.push_back(entry);
  }
  env_strings.push_back("__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json");
  env_strings.push_back(std::string(kChildEnv) + "=" + out_path);
  std::vector<char*> env;
  for (auto& entry : env_strings) env.push_back(entry.data());
  env.push_back(nullptr);
  std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::string filter = "--gtest_filter=RenderNoEgl.ChildConstructsARenderer";
  char* argv[] = {self.data(), filter.data(), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t child = 0;
  ASSERT_EQ(posix_spawn(&child, self.c_str(), &actions, nullptr, argv, env.data()), 0);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  std::ifstream in(out_path);
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove(out_path);
  const std::string message = text.str();
  EXPECT_EQ(message.rfind("RenderError: ", 0), 0u) << message;
  EXPECT_NE(message.find("no EGL display"), std::string::npos) << message;
  EXPECT_NE(message.find("EGL_MESA_platform_surfaceless"), std::string::npos) << message;
  EXPECT_NE(message.find("libegl-mesa0"), std::string::npos) << message;
}

}  // namespace
}  // namespace shufa::render
