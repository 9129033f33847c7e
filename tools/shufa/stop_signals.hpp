// Ctrl-C while the arm moves: the CLI's commands that stream (write, arm park) stop the arm
// instead of leaving the controller running what it holds.
#pragma once

#include <pthread.h>

#include <csignal>
#include <cstdlib>
#include <mutex>
#include <thread>

#include "dispatch/dispatch.hpp"

namespace shufa::cli {

/// Ctrl-C and SIGTERM: blocked in every thread (OpenCV starts its own) and taken by one
/// watcher, since a signal handler may not call into the streamer. Before streaming starts a
/// signal ends the process (nothing was sent); while streaming it stops the arm.
class StopSignals {
 public:
  StopSignals() {
    sigemptyset(&signals_);
    for (int signal : {SIGINT, SIGTERM, SIGUSR1}) sigaddset(&signals_, signal);
    pthread_sigmask(SIG_BLOCK, &signals_, nullptr);
    watcher_ = std::thread([this] { watch(); });
  }
  ~StopSignals() {
    pthread_kill(watcher_.native_handle(), SIGUSR1);
    watcher_.join();
    pthread_sigmask(SIG_UNBLOCK, &signals_, nullptr);
  }
  void attach(dispatch::Streamer* streamer) {
    std::lock_guard lock(mutex_);
    streamer_ = streamer;
  }

 private:
  void watch() {
    for (;;) {
      int signal = 0;
      sigwait(&signals_, &signal);
      if (signal == SIGUSR1) return;
      std::lock_guard lock(mutex_);
      if (!streamer_) std::_Exit(130);
      // Every signal stops again: exiting instead would close the connection and leave the
      // controller running what it holds.
      streamer_->stop();
    }
  }
  sigset_t signals_;
  std::mutex mutex_;
  dispatch::Streamer* streamer_ = nullptr;
  std::thread watcher_;
};

/// Attaches a streamer for the scope's length.
class AttachedStreamer {
 public:
  AttachedStreamer(StopSignals& signals, dispatch::Streamer& streamer) : signals_(signals) {
    signals_.attach(&streamer);
  }
  ~AttachedStreamer() { signals_.attach(nullptr); }
  AttachedStreamer(const AttachedStreamer&) = delete;
  AttachedStreamer& operator=(const AttachedStreamer&) = delete;

 private:
  StopSignals& signals_;
};

}  // namespace shufa::cli
