// At most N holders at once, admitted in the order they asked. A semaphore may let a late
// arrival in ahead of one that has waited long; under a crowd of uploads that makes the
// slowest answers several times slower than the typical one.
#pragma once

#include <condition_variable>
#include <deque>
#include <mutex>

namespace shufa::server {

class FairSlots {
 public:
  explicit FairSlots(int slots) : free_(slots) {}

  /// A slot held until destruction.
  class Hold {
   public:
    explicit Hold(FairSlots& owner) : owner_(&owner) {}
    Hold(Hold&& other) noexcept : owner_(other.owner_) { other.owner_ = nullptr; }
    Hold(const Hold&) = delete;
    Hold& operator=(const Hold&) = delete;
    Hold& operator=(Hold&&) = delete;
    ~Hold() {
      if (owner_) owner_->release();
    }

   private:
    FairSlots* owner_;
  };

  /// Waits for a free slot and for every earlier caller to have had one.
  Hold acquire() {
    std::unique_lock lock(mutex_);
    if (free_ > 0 && queue_.empty()) {
      --free_;
      return Hold(*this);
    }
    Waiter me;
    queue_.push_back(&me);
    me.granted.wait(lock, [&] { return me.slot; });
    return Hold(*this);
  }

  /// Callers waiting now (for tests).
  int waiting() {
    std::lock_guard lock(mutex_);
    return static_cast<int>(queue_.size());
  }

 private:
  struct Waiter {
    std::condition_variable granted;
    bool slot = false;
  };

  // A freed slot goes straight to the longest waiter: only that thread wakes.
  void release() {
    std::lock_guard lock(mutex_);
    if (queue_.empty()) {
      ++free_;
      return;
    }
    Waiter* next = queue_.front();
    queue_.pop_front();
    next->slot = true;
    next->granted.notify_one();
  }

  std::mutex mutex_;
  std::deque<Waiter*> queue_;
  int free_;
};

}  // namespace shufa::server
