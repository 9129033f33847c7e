// The server's storage: one SQLite database (data_dir/shufa.sqlite3) for characters, teacher
// labels and jobs, and each character's images as files in data_dir/characters/<id>/. Every
// call that returned has reached the disk (files fsynced before their row commits, WAL with
// synchronous=FULL), so a killed server or a power cut loses nothing it acknowledged.
#pragma once

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "storage/states.hpp"

struct sqlite3;

namespace shufa::server {

namespace detail {
struct Database;
}

/// Any storage failure, and any argument the store refuses. The message names the data
/// directory or file and the cause (disk full, read-only, not a database, corrupt, ...).
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A write refused for want of space: the disk or a quota is full, or a file size limit
/// (RLIMIT_FSIZE) was reached. The server answers it 507 Insufficient Storage.
class StoreFullError : public StoreError {
 public:
  using StoreError::StoreError;
};

/// A decomposed character.
struct CharacterRow {
  std::string id;           ///< 16 lowercase hex characters.
  std::string created_at;   ///< ISO 8601 UTC, milliseconds: 2025-01-31T12:00:00.000Z.
  std::string image_name;   ///< The input image's file name inside characterDir(id).
  std::string result_json;  ///< The decomposition as JSON text, as given.
};

/// One teacher's naming of one stroke.
struct LabelRow {
  std::string character_id;
  int stroke = 0;       ///< The stroke's index in the decomposition, >= 0.
  std::string type;     ///< A cnchar stroke name or a five-class label; not empty.
  std::string teacher;  ///< Who labelled it; may be empty.
  std::string at;       ///< ISO 8601 UTC, set by the store.
};

/// A robot writing job.
struct JobRow {
  std::string id;            ///< 16 lowercase hex characters, set by addJob.
  std::string character_id;  ///< Empty when none, or when the character was deleted.
  std::string style, arm;
  JobState state = JobState::kPlanned;
  double progress = 0;
  std::string error;
  long last_acked_line = -1;
  std::string plan_json;
  std::string created_at, updated_at;  ///< ISO 8601 UTC, set by the store.
  std::string run_json = "{}";         ///< How far its last run got (elapsed_s, remaining_s, ...).
};

/// A demonstrated stroke as it was recorded or imported.
struct GestureRow {
  std::string id;  ///< Set by addGesture.
  std::string style, type, source;
  int samples = 0;
  std::string path_json;    ///< [[x, y], ...] in the file's units.
  std::string points_json;  ///< The 15 points stored in the style, character units.
  std::string created_at;   ///< Set by the store.
};

/// An imported set of labeled strokes.
struct DatasetRow {
  std::string id;  ///< Set by addDataset.
  std::string name;
  int strokes = 0;
  std::string content_json;  ///< The JSON data set (empty in lists).
  std::string created_at;
};

/// A trained (or training) stroke classifier.
struct ModelRow {
  std::string id;  ///< Set by addModel.
  std::string name;
  ModelState state = ModelState::kQueued;
  double progress = 0;
  std::string stage, params_json, report_json, error;
  std::string created_at, finished_at;
};

/// The storage of one data directory. Thread-safe: every method may be called from several
/// threads at once (one connection behind a mutex; file writes run outside it).
class Store {
 public:
  /// Opens or creates data_dir and its database (WAL, foreign keys on, synchronous=FULL) and
  /// migrates the schema to the newest version, one transaction per migration. Throws
  /// StoreError for an unwritable directory, a file that is not a database, or a schema newer
  /// than this build. busy_timeout: how long a write waits for another process's lock.
  explicit Store(const std::filesystem::path& data_dir,
                 std::chrono::milliseconds busy_timeout = std::chrono::seconds(5));
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  /// The schema version of the database (PRAGMA user_version); latestSchemaVersion() once open.
  int schemaVersion() const;
  /// The newest schema version this build knows.
  static int latestSchemaVersion();
  /// The data directory, absolute.
  const std::filesystem::path& dataDir() const;

  /// The access token: 64 hex characters, made at first call from /dev/urandom and kept in
  /// data_dir/token (mode 0600); the same on every later start. `created` says whether this
  /// call made it, so that the server prints it once.
  std::string token(bool* created = nullptr);

  /// Stores a character: the image durably as characterDir(id)/("input" + extension),
  /// extension being empty or a dot and 1-8 letters or digits, then the row and each of
  /// `files` (plain names of letters, digits, '.', '_', '-', not starting with '.', not the
  /// image's) in one transaction. Returns the new id. All or nothing: on failure no row
  /// exists and the directory is removed.
  std::string addCharacter(const std::vector<unsigned char>& image_bytes,
                           const std::string& extension, const std::string& result_json,
                           const std::map<std::string, std::vector<unsigned char>>& files);
  /// The character, or nullopt when there is none (an id that is not 16 hex included).
  std::optional<CharacterRow> character(const std::string& id) const;
  /// One of a character's files by name, as addCharacter stored it (or, for a character
  /// stored by a version that kept them there, from its directory); nullopt when it has none.
  std::optional<std::vector<unsigned char>> characterFile(const std::string& id,
                                                          const std::string& name) const;
  /// Up to `limit` characters, newest first, skipping `offset`; negative numbers count as 0.
  std::vector<CharacterRow> characters(int limit, int offset) const;
  /// data_dir/characters/<id>; throws StoreError unless id is 16 lowercase hex characters, so
  /// that no id from a URL can reach outside the directory.
  std::filesystem::path characterDir(const std::string& id) const;
  /// Deletes the character, its labels (ON DELETE CASCADE) and its files; its jobs are kept as
  /// history with an empty character_id (ON DELETE SET NULL). False when there was none.
  bool deleteCharacter(const std::string& id);

  /// Appends a label (history is never rewritten; the latest per stroke wins). Throws
  /// StoreError for an unknown character, a negative stroke or an empty type.
  void addLabel(const LabelRow& label);
  /// The latest label of each labelled stroke, by stroke.
  std::vector<LabelRow> labels(const std::string& character_id) const;
  /// Every label of the character, oldest first.
  std::vector<LabelRow> labelHistory(const std::string& character_id) const;

  /// Stores a job and returns its new id (id, created_at and updated_at of `job` are ignored).
  /// Throws StoreError for a character_id that names no character.
  std::string addJob(JobRow job);
  /// Sets a job's state, progress, error, last acknowledged line and run (and updated_at);
  /// throws StoreError for an unknown id. Each call is one fsync: throttle progress updates.
  void updateJob(const std::string& id, JobState state, double progress, const std::string& error,
                 long last_acked_line, const std::string& run_json = "{}");
  /// The job, or nullopt when there is none.
  std::optional<JobRow> job(const std::string& id) const;
  /// Up to `limit` jobs, newest first.
  std::vector<JobRow> jobs(int limit) const;
  /// For start-up: jobs left "running" or "paused" by a server that was killed become "failed"
  /// with error "the server stopped during the job". Returns how many.
  int failInterruptedJobs();

  /// The latest label of every labelled stroke of every character.
  std::vector<LabelRow> allLabels() const;

  /// Gestures: stored, read, listed newest first (all styles when `style` is empty), deleted.
  std::string addGesture(GestureRow gesture);
  std::optional<GestureRow> gesture(const std::string& id) const;
  std::vector<GestureRow> gestures(const std::string& style, int limit) const;
  bool deleteGesture(const std::string& id);

  /// Data sets: stored, read whole, listed newest first without content, deleted.
  std::string addDataset(DatasetRow dataset);
  std::optional<DatasetRow> dataset(const std::string& id) const;
  std::vector<DatasetRow> datasets() const;
  bool deleteDataset(const std::string& id);

  /// Models: stored, updated (state, progress, stage, report, error, finished_at), read,
  /// listed newest first. Each update is one fsync.
  std::string addModel(ModelRow model);
  void updateModel(const ModelRow& model);
  std::optional<ModelRow> model(const std::string& id) const;
  std::vector<ModelRow> models(int limit) const;
  /// For start-up: models left queued or training become failed. Returns how many.
  int failInterruptedModels();

  /// Server settings that outlive a restart (the active model, the controller URL).
  std::optional<std::string> setting(const std::string& key) const;
  void setSetting(const std::string& key, const std::string& value);

 private:
  struct CloseDatabase {
    void operator()(sqlite3* db) const;
  };

  detail::Database database() const;
  void openDatabase(std::chrono::milliseconds busy_timeout);
  void migrate();
  std::filesystem::path charactersRoot() const;
  std::pair<std::string, std::filesystem::path> makeCharacterDir() const;
  void insertCharacterRow(const std::string& id, const std::string& image_name,
                          const std::string& result_json,
                          const std::map<std::string, std::vector<unsigned char>>& files);
  void requireCharacter(const std::string& id, const std::string& action) const;
  std::vector<LabelRow> queryLabels(const char* sql, const std::string& character_id) const;

  std::filesystem::path data_dir_;
  std::filesystem::path db_path_;
  mutable std::mutex mutex_;  ///< Guards db_ and the token file.
  std::unique_ptr<sqlite3, CloseDatabase> db_;
};

}  // namespace shufa::server
