// Shared assertions of the gesture tests.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "gesture/gesture.hpp"

namespace shufa::gesture {

/// Succeeds when `read` throws a GestureError whose message starts with "where: " (e.g.
/// "bad.csv:3: ") and contains `reason`.
inline ::testing::AssertionResult failsAt(const std::function<void()>& read,
                                          const std::string& where, const std::string& reason) {
  try {
    read();
  } catch (const GestureError& error) {
    const std::string message = error.what();
    if (message.rfind(where + ": ", 0) == 0 && message.find(reason) != std::string::npos) {
      return ::testing::AssertionSuccess();
    }
    return ::testing::AssertionFailure() << "message: " << message;
  }
  return ::testing::AssertionFailure() << "no GestureError";
}

}  // namespace shufa::gesture
