#include "render_worker.hpp"

namespace shufa::server {

namespace {
constexpr size_t kMaxRenderers = 4;
}

RenderWorker::RenderWorker() : thread_(&RenderWorker::run, this) {}

RenderWorker::~RenderWorker() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void RenderWorker::run() {
  for (;;) {
    Task task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !tasks_.empty(); });
      if (tasks_.empty()) break;  // stopping, nothing left
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    task.work();
  }
  renderers_.clear();  // GL objects go with the thread that made them
}

void RenderWorker::submit(std::function<void()> work) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw render::RenderError("the render worker is stopping");
    tasks_.push_back({std::move(work)});
  }
  wake_.notify_one();
}

render::Renderer& RenderWorker::rendererFor(const render::RenderParams& params) {
  const auto key = std::make_tuple(params.width, params.height, params.samples);
  auto found = renderers_.find(key);
  if (found != renderers_.end()) return *found->second;
  if (renderers_.size() >= kMaxRenderers) renderers_.erase(renderers_.begin());
  auto made = std::make_unique<render::Renderer>(params);
  return *renderers_.emplace(key, std::move(made)).first->second;
}

cv::Mat RenderWorker::render(const render::Scene& scene, const render::Camera& camera,
                             const render::RenderParams& params) {
  std::promise<cv::Mat> promise;
  auto frame = promise.get_future();
  submit([&] {
    try {
      promise.set_value(rendererFor(params).render(scene, camera));
    } catch (...) {
      promise.set_exception(std::current_exception());
    }
  });
  return frame.get();
}

bool RenderWorker::available(std::string* about) {
  std::promise<std::string> promise;
  auto name = promise.get_future();
  submit([&] {
    try {
      promise.set_value(rendererFor(render::RenderParams{}).rendererName());
    } catch (...) {
      promise.set_exception(std::current_exception());
    }
  });
  try {
    const std::string renderer = name.get();
    if (about) *about = renderer;
    return true;
  } catch (const std::exception& error) {
    if (about) *about = error.what();
    return false;
  }
}

}  // namespace shufa::server
