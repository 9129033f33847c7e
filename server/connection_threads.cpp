#include "connection_threads.hpp"

#include <thread>
#include <utility>

namespace shufa::server {

void ConnectionThreads::enqueue(std::function<void()> connection) {
  std::lock_guard lock(mutex_);
  if (running_ >= limit_) {
    waiting_.push_back(std::move(connection));
    return;
  }
  ++running_;
  std::thread([this, first = std::move(connection)]() mutable { serve(std::move(first)); })
      .detach();
}

void ConnectionThreads::serve(std::function<void()> connection) {
  for (;;) {
    connection();
    std::unique_lock lock(mutex_);
    if (waiting_.empty()) {
      --running_;
      idle_.notify_all();
      return;  // the last access to this object: shutdown() waits for running_ == 0
    }
    connection = std::move(waiting_.front());
    waiting_.pop_front();
  }
}

void ConnectionThreads::shutdown() {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [this] { return running_ == 0 && waiting_.empty(); });
}

}  // namespace shufa::server
