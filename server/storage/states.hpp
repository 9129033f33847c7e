// The states of a writing job and of a classifier's training, typed inside the server and
// named only where they leave it: in JSON answers and in the database.
#pragma once

#include <optional>
#include <string_view>

namespace shufa::server {

enum class JobState { kPlanned, kRunning, kPaused, kDone, kFailed, kCancelled };
enum class ModelState { kQueued, kTraining, kDone, kFailed, kCancelled };

/// "planned", "running", "paused", "done", "failed", "cancelled".
std::string_view nameOf(JobState state);
/// "queued", "training", "done", "failed", "cancelled".
std::string_view nameOf(ModelState state);
/// The state of that name; nullopt for any other text.
std::optional<JobState> jobStateNamed(std::string_view name);
std::optional<ModelState> modelStateNamed(std::string_view name);

/// Done, failed or cancelled: nothing more will happen to it.
constexpr bool isFinal(JobState state) {
  return state == JobState::kDone || state == JobState::kFailed || state == JobState::kCancelled;
}
constexpr bool isFinal(ModelState state) {
  return state == ModelState::kDone || state == ModelState::kFailed ||
         state == ModelState::kCancelled;
}

}  // namespace shufa::server
