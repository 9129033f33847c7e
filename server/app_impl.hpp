// The server's state and its route groups (internal to server/). Each route file adds one
// group of routes; all of them only translate HTTP to engine and storage calls.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "app.hpp"
#include "armsim/simulator.hpp"
#include "control/plan.hpp"
#include "fair_slots.hpp"
#include "http_util.hpp"
#include "job_runner.hpp"
#include "learn/classify.hpp"
#include "model_trainer.hpp"
#include "order/order.hpp"
#include "render_worker.hpp"
#include "storage/store.hpp"

// Last: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's templates.
#include <httplib.h>

namespace shufa::server {

using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

/// What the preview of a job needs, read once from its stored plan (routes_render.cpp).
struct JobPreview;

struct App::Impl {
  ServerOptions options;
  Store store;
  std::string token;
  bool token_created = false;
  std::optional<order::StrokeOrderModel> order_model;
  std::unique_ptr<armsim::Simulator> simulator;
  std::unique_ptr<JobRunner> runner;
  std::unique_ptr<ModelTrainer> trainer;
  std::unique_ptr<RenderWorker> render_worker;
  httplib::Server http;
  int listen_fd = -1;  // the listening socket, seen by the socket options hook at bind
  // Decompositions at once: one per core (at most 4), which bounds memory; more would only
  // queue inside the CPU. First come, first served.
  FairSlots decompose_slots{
      static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 4u))};
  std::mutex styles_mutex;          // style files are read, changed and written whole
  std::atomic<int> park_count_{0};  // park-N ids of the runner's own jobs

  explicit Impl(ServerOptions given);
  ~Impl();

  enum class Method { kGet, kPost, kPut, kDelete };
  /// Registers a handler that answers HttpError, engine and storage errors as JSON.
  void guard(Method method, const std::string& pattern, Handler handler);

  /// Answers with a long-lived stream (Server-Sent Events, MJPEG): `next` writes the next
  /// part and returns false to end it. At most kMaxStreams are open at once (HttpError 503
  /// beyond), which bounds the threads they hold; an exception inside ends the stream, not
  /// the process.
  static constexpr int kMaxStreams = 16;
  static constexpr int kMaxConnections = 256;  ///< Served at once, each on its own thread.
  void stream(httplib::Response& response, const std::string& content_type,
              std::function<bool(httplib::DataSink&)> next);

  /// Server-Sent Events (`event: NAME`, data the snapshot's JSON) whenever `snapshot()`
  /// changes (looked at every 0.2 s; sent again every 5 s as a heartbeat), until its "state"
  /// is done, failed or cancelled. A snapshot that throws ends the stream.
  void eventStream(httplib::Response& response, const std::string& name,
                   std::function<nlohmann::json()> snapshot);

  /// The classifier new decompositions use (the active model), or null when there is none.
  std::shared_ptr<const learn::StrokeClassifier> classifier() const;
  /// The classifier and its model id, read together (an activation may land between two
  /// separate reads).
  std::pair<std::shared_ptr<const learn::StrokeClassifier>, std::string> activeClassifier() const;
  std::string activeModelId() const;
  /// Loads a model file and makes it the one in use; throws on a bad file.
  void activateModel(const std::string& id, const std::string& path);
  /// activateModel, then the choice stored for the next start, as one step: two activations
  /// at once can otherwise leave the model in use disagreeing with the stored setting.
  void activateAndRemember(const std::string& id, const std::string& path);

  std::filesystem::path stylesDir() const { return store.dataDir() / "styles"; }
  std::filesystem::path modelsDir() const { return store.dataDir() / "models"; }
  std::filesystem::path armsDir() const { return store.dataDir() / "arms"; }
  static std::filesystem::path builtinArmsDir();
  /// The arm file of that name (the data directory's, else the built-in one); empty if none.
  std::filesystem::path armFile(const std::string& name) const;

  // Route groups, one per file.
  void addSystemRoutes();      // app.cpp: health, stop
  void addCharacterRoutes();   // routes_characters.cpp: characters, labels, labeling queue
  void addJobRoutes();         // routes_jobs.cpp: planning, dispatch, events
  void addStyleRoutes();       // routes_styles.cpp: gestures and styles
  void addLearnRoutes();       // routes_learn.cpp: data sets and models
  void addControllerRoutes();  // routes_controller.cpp: arm files; configure, test the controller
  void addRenderRoutes();      // routes_render.cpp: frames, streams and ink of a job
  /// POST /api/jobs/{id}/dispatch: checks and starts the job (routes_jobs.cpp).
  void dispatchJob(const JobRow& row, const nlohmann::json& body);

  /// The job's preview data (cached); HttpError 404/409 when there is no such planned job.
  std::shared_ptr<const JobPreview> jobPreview(const std::string& job_id);

  /// The character document as GET /api/characters/{id} answers it; 404 if there is none.
  /// A character as GET /api/characters/{id} answers; `stored`, when given, is its document
  /// as just stored (not parsed back from the database), taken over.
  nlohmann::json characterJson(const std::string& id,
                               std::optional<nlohmann::json> stored = std::nullopt);

 private:
  std::shared_ptr<std::atomic<int>> open_streams_ = std::make_shared<std::atomic<int>>(0);
  std::mutex activation_mutex_;  // one activation (load, switch, store) at a time
  mutable std::mutex classifier_mutex_;
  std::shared_ptr<const learn::StrokeClassifier> classifier_;
  std::string active_model_ = "default";
  std::mutex previews_mutex_;
  std::map<std::string, std::shared_ptr<const JobPreview>> previews_;
  void startController();
};

}  // namespace shufa::server
