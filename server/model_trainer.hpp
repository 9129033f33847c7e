// Trains stroke classifiers in the background, one at a time, in the order asked: gather
// the strokes, cross-validate split by character, train the final model with probability
// estimates, write it. Progress and the result go to a callback (the server stores them).
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "learn/classify.hpp"

#include "storage/states.hpp"

namespace shufa::server {

struct TrainingRequest {
  std::string model_id;
  learn::SvmParams svm;
  learn::LabelSet labels = learn::LabelSet::kFull;
  int folds = 5;  ///< 0 or 1: no cross-validation.
  /// Runs on the training thread; throws to fail the training with its message.
  std::function<std::vector<learn::LabeledStroke>()> gather;
  std::filesystem::path model_path;  ///< Written whole (a temporary file renamed) when done.
};

struct TrainingStatus {
  ModelState state = ModelState::kQueued;
  double progress = 0;
  std::string stage;
  std::string error;
  nlohmann::json report = nlohmann::json::object();  ///< strokes, classes, cv, ...
};

class ModelTrainer {
 public:
  using ChangeCallback = std::function<void(const std::string& model_id, const TrainingStatus&)>;
  explicit ModelTrainer(ChangeCallback on_change);
  /// Cancels what is queued and stops calling back; a libsvm solve in progress is left to
  /// finish on its own (it cannot be interrupted) and its result is dropped.
  ~ModelTrainer();
  ModelTrainer(const ModelTrainer&) = delete;
  ModelTrainer& operator=(const ModelTrainer&) = delete;

  void enqueue(TrainingRequest request);
  /// Cancels a queued or training model (training stops at its next step); false otherwise.
  bool cancel(const std::string& model_id);
  /// The live status of a queued or training model, or of one that ended in this process.
  std::optional<TrainingStatus> status(const std::string& model_id) const;

  struct Shared;  ///< Opaque: what the worker thread shares with this object.

 private:
  std::shared_ptr<Shared> shared_;
};

}  // namespace shufa::server
