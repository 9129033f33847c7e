#include "storage/states.hpp"

#include <array>
#include <utility>

namespace shufa::server {
namespace {

constexpr std::array<std::pair<JobState, std::string_view>, 6> kJobNames = {{
    {JobState::kPlanned, "planned"},
    {JobState::kRunning, "running"},
    {JobState::kPaused, "paused"},
    {JobState::kDone, "done"},
    {JobState::kFailed, "failed"},
    {JobState::kCancelled, "cancelled"},
}};
constexpr std::array<std::pair<ModelState, std::string_view>, 5> kModelNames = {{
    {ModelState::kQueued, "queued"},
    {ModelState::kTraining, "training"},
    {ModelState::kDone, "done"},
    {ModelState::kFailed, "failed"},
    {ModelState::kCancelled, "cancelled"},
}};

template <typename State, size_t N>
std::string_view nameIn(const std::array<std::pair<State, std::string_view>, N>& names,
                        State state) {
  for (const auto& [value, name] : names) {
    if (value == state) return name;
  }
  return "unknown";
}

template <typename State, size_t N>
std::optional<State> stateIn(const std::array<std::pair<State, std::string_view>, N>& names,
                             std::string_view name) {
  for (const auto& [value, text] : names) {
    if (text == name) return value;
  }
  return std::nullopt;
}

}  // namespace

std::string_view nameOf(JobState state) { return nameIn(kJobNames, state); }
std::string_view nameOf(ModelState state) { return nameIn(kModelNames, state); }
std::optional<JobState> jobStateNamed(std::string_view name) { return stateIn(kJobNames, name); }
std::optional<ModelState> modelStateNamed(std::string_view name) {
  return stateIn(kModelNames, name);
}

}  // namespace shufa::server
