// The server's task queue: a thread for each connection, up to a bound. httplib keeps a
// kept-alive connection on its worker for as long as the client keeps it busy, so with a
// fixed pool a crowd of polling clients holds every worker and STOP waits for one to quit;
// here a new connection gets a thread of its own while fewer than `limit` are open.
#pragma once

#include <httplib.h>

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>

namespace shufa::server {

class ConnectionThreads : public httplib::TaskQueue {
 public:
  /// Beyond `limit` connections at once, new ones wait for a thread (memory stays bounded).
  explicit ConnectionThreads(std::size_t limit) : limit_(limit) {}
  ~ConnectionThreads() override { shutdown(); }

  void enqueue(std::function<void()> connection) override;
  /// Returns once every connection taken has been served.
  void shutdown() override;

 private:
  void serve(std::function<void()> connection);

  const std::size_t limit_;
  std::mutex mutex_;
  std::condition_variable idle_;
  std::deque<std::function<void()>> waiting_;
  std::size_t running_ = 0;
};

}  // namespace shufa::server
