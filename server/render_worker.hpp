// The one thread that makes GL calls: frames are rendered there, in the order asked, and
// handed back to the HTTP threads that wait for them (render::Renderer is not thread-safe,
// and a GL context belongs to one thread).
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "render/render.hpp"

namespace shufa::server {

class RenderWorker {
 public:
  RenderWorker();  ///< Starts the thread; renderers are made on it when first needed.
  ~RenderWorker();
  RenderWorker(const RenderWorker&) = delete;
  RenderWorker& operator=(const RenderWorker&) = delete;

  /// Renders on the worker thread and waits. Throws render::RenderError when no renderer can
  /// be made here (no EGL), naming what is missing. `scene.arm` must outlive the call.
  cv::Mat render(const render::Scene& scene, const render::Camera& camera,
                 const render::RenderParams& params);
  /// Whether frames can be rendered (tries once), and the GL renderer's name or the error.
  bool available(std::string* about);

 private:
  struct Task {
    std::function<void()> work;
  };
  void run();
  void submit(std::function<void()> work);
  render::Renderer& rendererFor(const render::RenderParams& params);  // worker thread only

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Task> tasks_;
  bool stopping_ = false;
  // Worker thread only: a renderer per frame size, so that clients of several sizes do not
  // rebuild framebuffers on every frame.
  std::map<std::tuple<int, int, int>, std::unique_ptr<render::Renderer>> renderers_;
  std::thread thread_;
};

}  // namespace shufa::server
