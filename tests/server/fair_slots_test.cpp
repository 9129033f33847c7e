// FairSlots: never more holders than slots, and admitted in the order they asked.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "fair_slots.hpp"

namespace shufa::server {
namespace {

void waitUntil(const std::function<bool()>& done) {
  for (int i = 0; i < 5000 && !done(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(done());
}

TEST(FairSlots, AdmitsInTheOrderOfAsking) {
  FairSlots slots(1);
  std::vector<int> admitted;
  std::mutex admitted_mutex;
  std::vector<std::thread> threads;
  {
    const FairSlots::Hold first = slots.acquire();
    for (int i = 0; i < 8; ++i) {
      threads.emplace_back([&, i] {
        const FairSlots::Hold hold = slots.acquire();
        std::lock_guard lock(admitted_mutex);
        admitted.push_back(i);
      });
      // The next thread asks only once this one waits.
      waitUntil([&] { return slots.waiting() == i + 1; });
    }
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(admitted, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(slots.waiting(), 0);
}

TEST(FairSlots, NeverMoreHoldersThanSlots) {
  FairSlots slots(3);
  std::atomic<int> holding{0}, most{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 12; ++i) {
    threads.emplace_back([&] {
      for (int k = 0; k < 50; ++k) {
        const FairSlots::Hold hold = slots.acquire();
        const int now = ++holding;
        int seen = most.load();
        while (now > seen && !most.compare_exchange_weak(seen, now)) {
        }
        std::this_thread::yield();
        --holding;
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_LE(most.load(), 3);
  EXPECT_GE(most.load(), 1);
}

}  // namespace
}  // namespace shufa::server
