#include "model_trainer.hpp"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "http_util.hpp"
#include "learn/dataset.hpp"
#include "storage/files.hpp"

namespace shufa::server {

namespace fs = std::filesystem;

// Shared by the owner and the worker thread, which may outlive the owner while libsvm
// finishes a solve: `closed` tells it to drop its result and call back no more.
struct ModelTrainer::Shared {
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<TrainingRequest> queue;
  std::map<std::string, TrainingStatus> statuses;
  std::set<std::string> cancelled;
  ChangeCallback on_change;
  bool closed = false;
  bool worker_running = false;

  /// Applies `change` to the model's status and reports it; false once closed or cancelled.
  bool update(const std::string& id, const std::function<void(TrainingStatus&)>& change) {
    std::lock_guard lock(mutex);
    if (closed) return false;
    TrainingStatus& status = statuses[id];
    change(status);
    // Called under the lock, so that the owner's destructor waits for a call in progress.
    if (on_change) on_change(id, status);
    return cancelled.count(id) == 0;
  }
  bool isCancelled(const std::string& id) {
    std::lock_guard lock(mutex);
    return closed || cancelled.count(id) > 0;
  }
};

namespace {

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void train(const std::shared_ptr<ModelTrainer::Shared>& shared, TrainingRequest request);

}  // namespace

ModelTrainer::ModelTrainer(ChangeCallback on_change) : shared_(std::make_shared<Shared>()) {
  shared_->on_change = std::move(on_change);
}

ModelTrainer::~ModelTrainer() {
  std::lock_guard lock(shared_->mutex);
  shared_->closed = true;
  shared_->queue.clear();
  shared_->wake.notify_all();
}

void ModelTrainer::enqueue(TrainingRequest request) {
  std::lock_guard lock(shared_->mutex);
  shared_->statuses[request.model_id] = TrainingStatus{};
  shared_->queue.push_back(std::move(request));
  if (!shared_->worker_running) {
    shared_->worker_running = true;
    // Detached: the worker holds `shared` and may outlive this object (see ~ModelTrainer).
    std::thread([shared = shared_] {
      for (;;) {
        TrainingRequest next;
        {
          std::unique_lock lock(shared->mutex);
          if (shared->closed || shared->queue.empty()) {
            shared->worker_running = false;
            return;
          }
          next = std::move(shared->queue.front());
          shared->queue.pop_front();
        }
        train(shared, std::move(next));
      }
    }).detach();
  }
}

bool ModelTrainer::cancel(const std::string& model_id) {
  std::unique_lock lock(shared_->mutex);
  const auto found = shared_->statuses.find(model_id);
  if (found == shared_->statuses.end()) return false;
  TrainingStatus& status = found->second;
  if (isFinal(status.state)) return false;
  shared_->cancelled.insert(model_id);
  for (auto it = shared_->queue.begin(); it != shared_->queue.end(); ++it) {
    if (it->model_id != model_id) continue;
    shared_->queue.erase(it);
    status.state = ModelState::kCancelled;
    status.stage = "cancelled before it started";
    if (shared_->on_change) shared_->on_change(model_id, status);
    break;
  }
  return true;
}

std::optional<TrainingStatus> ModelTrainer::status(const std::string& model_id) const {
  std::lock_guard lock(shared_->mutex);
  const auto found = shared_->statuses.find(model_id);
  if (found == shared_->statuses.end()) return std::nullopt;
  return found->second;
}

namespace {

// Shares of the progress bar: gathering, cross-validation, the final model.
constexpr double kGatherShare = 0.05;
constexpr double kValidationShare = 0.55;

void train(const std::shared_ptr<ModelTrainer::Shared>& shared, TrainingRequest request) {
  const std::string id = request.model_id;
  const auto start = std::chrono::steady_clock::now();
  const auto stageIs = [&](double progress, const std::string& stage) {
    return shared->update(id, [&](TrainingStatus& s) {
      s.state = ModelState::kTraining;
      s.progress = progress;
      s.stage = stage;
    });
  };
  const auto end = [&](ModelState state, const std::string& error, const nlohmann::json& report) {
    std::lock_guard lock(shared->mutex);
    if (shared->closed) return;
    TrainingStatus& s = shared->statuses[id];
    s.state = state;
    s.error = error;
    if (state == ModelState::kDone) s.progress = 1;
    s.stage = nameOf(state);
    if (!report.is_null()) s.report = report;
    if (shared->on_change) shared->on_change(id, s);
  };
  nlohmann::json report = nlohmann::json::object();
  try {
    if (!stageIs(0, "gathering the strokes")) return end(ModelState::kCancelled, "", nullptr);
    std::vector<learn::LabeledStroke> strokes = learn::withLabels(request.gather(), request.labels);
    std::set<std::string> characters;
    for (const auto& s : strokes) characters.insert(s.character);
    report["strokes"] = strokes.size();
    report["characters"] = characters.size();
    report["classes"] = learn::datasetClasses(strokes);
    report["cv"] = nullptr;
    if (request.folds >= 2) {
      const int folds = request.folds;
      if (!stageIs(kGatherShare, "cross-validation fold 1 of " + std::to_string(folds)))
        return end(ModelState::kCancelled, "", report);
      std::optional<learn::CrossValidation> validation;
      try {
        validation = learn::crossValidate(
            strokes, request.svm, folds,
            [&](int done, int total) {
              if (done < total) {
                stageIs(kGatherShare + kValidationShare * done / total,
                        "cross-validation fold " + std::to_string(done + 1) + " of " +
                            std::to_string(total));
              }
            },
            [&] { return shared->isCancelled(id); });
      } catch (const learn::TrainingCancelled&) {
        throw;
      } catch (const learn::ClassifyError& error) {
        // Too few characters or types to hold any out: the model is still worth having.
        report["cv_error"] = error.what();
      }
      if (validation) {
        report["cv"] = {{"folds", validation->folds},
                        {"accuracy", validation->accuracy},
                        {"confusion", learn::confusionJson(validation->confusion)}};
      }
    }
    const double trained_share =
        request.folds >= 2 ? kGatherShare + kValidationShare : kGatherShare;
    if (!stageIs(trained_share,
                 "training the final model on " + std::to_string(strokes.size()) + " strokes"))
      return end(ModelState::kCancelled, "", report);
    learn::SvmParams svm = request.svm;
    svm.probability = true;
    const auto model = learn::StrokeClassifier::train(strokes, svm, request.labels);
    if (shared->isCancelled(id)) return end(ModelState::kCancelled, "", report);
    detail::createDirectoriesDurably(request.model_path.parent_path());
    const fs::path temporary = request.model_path.string() + ".tmp";
    model.save(temporary.string());
    // A model that reached "done" must activate: it is loaded back and asked once first.
    try {
      learn::StrokeClassifier::load(temporary.string()).predict(strokes.front().features);
    } catch (const learn::ClassifyError& error) {
      fs::remove(temporary);
      throw learn::ClassifyError(std::string("the trained model does not load back: ") +
                                 withoutPath(error.what(), temporary.string(), "its file"));
    }
    // On the disk before it is "done": a power cut must not leave a done model without a file.
    detail::syncFile(temporary);
    fs::rename(temporary, request.model_path);
    detail::syncDirectory(request.model_path.parent_path());
    report["support_vectors"] = model.supportVectors();
    report["training_seconds"] = secondsSince(start);
    end(ModelState::kDone, "", report);
  } catch (const learn::TrainingCancelled&) {
    end(ModelState::kCancelled, "", report);
  } catch (const learn::ClassifyError& error) {
    end(ModelState::kFailed, error.what(), report);
  } catch (const std::exception& error) {
    end(ModelState::kFailed, error.what(), report);
  }
}

}  // namespace
}  // namespace shufa::server
