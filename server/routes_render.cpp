// The preview of a job: a frame at time t from a camera, an MJPEG stream of the whole
// writing, a live view from the controller's position during dispatch, and the paper view
// of the ink. Frames are rendered by the render worker, never on an HTTP thread.

#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "app_impl.hpp"
#include "codec/codec.hpp"
#include "pipeline/result_json.hpp"
#include "requests.hpp"

namespace shufa::server {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct JobPreview {
  control::Arm arm;
  control::JointProgram program;
  std::vector<double> times_s;        ///< Of each waypoint.
  std::vector<int> waypoint_of_line;  ///< G-code line -> the waypoint its move reaches (-1).
  std::vector<cv::Rect2d> boxes_px;   ///< Each character's box in the input image.
  control::Layout layout;
  cv::Size input_size;
};

namespace {

constexpr size_t kPreviewsKept = 16;
constexpr double kMaxFps = 30;

double param(const httplib::Request& request, const char* name, double fallback, double low,
             double high) {
  if (!request.has_param(name)) return fallback;
  const std::string text = request.get_param_value(name);
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(value) || value < low || value > high) {
    throw HttpError(400, std::string("\"") + name + "\" must be a number in [" + json(low).dump() +
                             ", " + json(high).dump() + "]");
  }
  return value;
}

render::Camera cameraOf(const httplib::Request& request) {
  render::Camera camera;
  camera.azimuth_deg = param(request, "az", camera.azimuth_deg, -3600, 3600);
  camera.elevation_deg = param(request, "el", camera.elevation_deg, -89, 89);
  camera.distance_mm = param(request, "dist", camera.distance_mm, 50, 20000);
  camera.target_mm.x() = param(request, "tx", camera.target_mm.x(), -10000, 10000);
  camera.target_mm.y() = param(request, "ty", camera.target_mm.y(), -10000, 10000);
  camera.target_mm.z() = param(request, "tz", camera.target_mm.z(), -10000, 10000);
  camera.fov_deg = param(request, "fov", camera.fov_deg, 5, 120);
  return camera;
}

render::RenderParams frameOf(const httplib::Request& request) {
  render::RenderParams params;
  params.width = static_cast<int>(param(request, "w", params.width, 16, 1920));
  params.height = static_cast<int>(param(request, "h", params.height, 16, 1920));
  return params;
}

std::string encode(const cv::Mat& frame, const std::string& format) {
  const auto bytes = format == "jpeg" ? codec::encodeJpeg(frame, 85) : codec::encodePng(frame);
  return {bytes.begin(), bytes.end()};
}

render::Scene sceneAt(const JobPreview& preview, double t_s) {
  render::Scene scene;
  scene.arm = &preview.arm;
  scene.board = preview.program.board;
  scene.q_rad = render::jointsAt(preview.program, t_s);
  scene.ink = render::inkUpTo(preview.arm, preview.program, t_s);
  return scene;
}

std::string multipartFrame(const std::string& jpeg) {
  return "--shufa-frame\r\nContent-Type: image/jpeg\r\nContent-Length: " +
         std::to_string(jpeg.size()) + "\r\n\r\n" + jpeg + "\r\n";
}

}  // namespace

std::shared_ptr<const JobPreview> App::Impl::jobPreview(const std::string& job_id) {
  {
    std::lock_guard lock(previews_mutex_);
    if (const auto found = previews_.find(job_id); found != previews_.end()) return found->second;
  }
  const auto row = store.job(job_id);
  if (!row) throw HttpError(404, "no job " + job_id);
  const json plan = json::parse(row->plan_json);
  if (!plan.contains("gcode"))
    throw HttpError(409, "job " + job_id + " failed preflight: nothing to show");
  const fs::path arm_file = armFile(row->arm);
  if (arm_file.empty()) throw HttpError(409, "the job's arm " + row->arm + " is gone");
  auto preview = std::make_shared<JobPreview>();
  preview->arm = control::readArm(arm_file.string());
  const auto lines = plan["gcode"].get<std::vector<std::string>>();
  try {
    preview->program =
        render::programFromGcode(lines, preview->arm, {}, &preview->waypoint_of_line);
  } catch (const render::RenderError& error) {
    throw HttpError(
        409, "job " + job_id + " cannot be shown with arm " + row->arm + ": " + error.what());
  }
  preview->times_s = render::waypointTimes(preview->program);
  preview->layout = storedLayoutOf(plan);
  if (const auto character = store.character(row->character_id)) {
    auto stored = pipeline::storedReadingOf(json::parse(character->result_json));
    preview->input_size = stored.input_px;
    preview->boxes_px = std::move(stored.boxes_px);
  }
  std::lock_guard lock(previews_mutex_);
  if (previews_.size() >= kPreviewsKept) previews_.erase(previews_.begin());
  previews_[job_id] = preview;
  return preview;
}

void App::Impl::addRenderRoutes() {
  guard(Method::kGet, "/api/render", [this](const httplib::Request&, httplib::Response& response) {
    std::string about;
    const bool available = render_worker->available(&about);
    sendJson(response, available ? json{{"available", true}, {"renderer", about}}
                                 : json{{"available", false}, {"error", about}});
  });
  const auto renderOrUnavailable = [this](const render::Scene& scene, const render::Camera& camera,
                                          const render::RenderParams& params) {
    try {
      return render_worker->render(scene, camera, params);
    } catch (const render::RenderError& error) {
      throw HttpError(503, std::string("no 3D preview on this server: ") + error.what());
    }
  };
  guard(Method::kGet, std::string("/api/jobs/") + kIdPattern + "/frame",
        [this, renderOrUnavailable](const httplib::Request& request, httplib::Response& response) {
          const auto preview = jobPreview(request.matches[1]);
          const double t = param(request, "t", 0, 0, 1e6);
          const std::string format =
              request.has_param("format") ? request.get_param_value("format") : "png";
          if (format != "png" && format != "jpeg") throw HttpError(400, "format is png or jpeg");
          const cv::Mat frame =
              renderOrUnavailable(sceneAt(*preview, t), cameraOf(request), frameOf(request));
          response.set_header("Cache-Control", "no-cache");
          response.set_content(encode(frame, format), format == "png" ? "image/png" : "image/jpeg");
        });
  guard(Method::kGet, std::string("/api/jobs/") + kIdPattern + "/ink.png",
        [this](const httplib::Request& request, httplib::Response& response) {
          const auto preview = jobPreview(request.matches[1]);
          if (preview->boxes_px.empty() || preview->input_size.area() == 0)
            throw HttpError(409, "the job's character is gone: no input frame to draw in");
          const double t = param(request, "t", preview->program.duration_s, 0, 1e6);
          const cv::Mat paper =
              render::paperView(render::inkUpTo(preview->arm, preview->program, t),
                                preview->boxes_px, preview->layout, preview->input_size);
          response.set_content(encode(paper, "png"), "image/png");
        });
  // The whole writing from `from` (s) to the end at `speed` times real time, `fps` frames a
  // second of wall time, as multipart/x-mixed-replace JPEG (an <img> plays it).
  guard(Method::kGet, std::string("/api/jobs/") + kIdPattern + "/stream",
        [this, renderOrUnavailable](const httplib::Request& request, httplib::Response& response) {
          const auto preview = jobPreview(request.matches[1]);
          const double from = param(request, "from", 0, 0, 1e6);
          const double fps = param(request, "fps", 15, 1, kMaxFps);
          const double speed = param(request, "speed", 1, 0.05, 20);
          const render::Camera camera = cameraOf(request);
          const render::RenderParams params = frameOf(request);
          // The first frame now, so that a missing renderer is a 503, not a broken stream.
          auto first = std::make_shared<cv::Mat>(
              renderOrUnavailable(sceneAt(*preview, from), camera, params));
          const auto start = std::make_shared<Clock::time_point>(Clock::now());
          auto frames = std::make_shared<long>(0);
          stream(response, "multipart/x-mixed-replace; boundary=shufa-frame",
                 [this, preview, from, fps, speed, camera, params, first, start,
                  frames](httplib::DataSink& sink) {
                   const double end = preview->program.duration_s;
                   const auto due = *start + std::chrono::duration<double>(*frames / fps);
                   std::this_thread::sleep_until(due);
                   const double t = std::min(end, from + (*frames / fps) * speed);
                   cv::Mat frame;
                   try {
                     frame = first->empty()
                                 ? render_worker->render(sceneAt(*preview, t), camera, params)
                                 : *first;
                   } catch (const std::exception&) {
                     return false;
                   }
                   first->release();
                   const std::string part = multipartFrame(encode(frame, "jpeg"));
                   if (!sink.write(part.data(), part.size())) return false;
                   ++*frames;
                   if (t >= end) sink.done();
                   return true;
                 });
        });
  // The arm where the controller says it is, and the ink of the lines it has acknowledged,
  // while the job runs; one last frame when it has ended.
  guard(Method::kGet, std::string("/api/jobs/") + kIdPattern + "/live",
        [this, renderOrUnavailable](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          const auto preview = jobPreview(id);
          const double fps = param(request, "fps", 10, 1, kMaxFps);
          const render::Camera camera = cameraOf(request);
          const render::RenderParams params = frameOf(request);
          const auto liveScene = [this, preview, id] {
            render::Scene scene = sceneAt(*preview, 0);
            const auto status = runner->status(id);
            const auto row = store.job(id);
            const long acked = status ? status->last_acked_line : row ? row->last_acked_line : -1;
            double t = 0;
            if (acked >= 0 && !preview->waypoint_of_line.empty()) {
              const long line = std::min<long>(acked, preview->waypoint_of_line.size() - 1);
              const int waypoint = preview->waypoint_of_line[line];
              if (waypoint >= 0) t = preview->times_s[waypoint];
            }
            if ((status ? status->state : row->state) == JobState::kDone)
              t = preview->program.duration_s;
            scene.ink = render::inkUpTo(preview->arm, preview->program, t);
            scene.q_rad = render::jointsAt(preview->program, t);
            if (status && status->position_deg.size() == preview->arm.joints.size()) {
              for (size_t j = 0; j < scene.q_rad.size(); ++j)
                scene.q_rad[j] = status->position_deg[j] * std::numbers::pi / 180;
            }
            const JobState state = status ? status->state : row->state;
            return std::make_pair(scene, state == JobState::kRunning || state == JobState::kPaused);
          };
          auto first =
              std::make_shared<cv::Mat>(renderOrUnavailable(liveScene().first, camera, params));
          stream(response, "multipart/x-mixed-replace; boundary=shufa-frame",
                 [this, liveScene, fps, camera, params, first](httplib::DataSink& sink) {
                   cv::Mat frame;
                   bool running = true;
                   try {
                     if (!first->empty()) {
                       frame = *first;
                       first->release();
                     } else {
                       std::this_thread::sleep_for(std::chrono::duration<double>(1 / fps));
                       auto [scene, still] = liveScene();
                       running = still;
                       frame = render_worker->render(scene, camera, params);
                     }
                   } catch (const std::exception&) {
                     return false;
                   }
                   const std::string part = multipartFrame(encode(frame, "jpeg"));
                   if (!sink.write(part.data(), part.size())) return false;
                   if (!running) sink.done();
                   return true;
                 });
        });
}

}  // namespace shufa::server
