#include "storage/store.hpp"

#include <sys/stat.h>

#include <cctype>
#include <iterator>
#include <system_error>

#include "storage/files.hpp"
#include "storage/sqlite.hpp"

namespace shufa::server {
namespace fs = std::filesystem;
using detail::Statement;
using detail::storedState;
using detail::Transaction;

namespace {

constexpr const char* kDatabaseName = "shufa.sqlite3";
constexpr const char* kTokenName = "token";
constexpr const char* kCharactersDirName = "characters";
constexpr std::size_t kIdBytes = 8;  // 16 hex characters
constexpr std::size_t kTokenBytes = 32;
constexpr const char* kInterruptedError = "the server stopped during the job";

// Numbered migrations: entry i takes the schema from version i to i + 1. A released entry is
// never edited; a change is a new entry at the end.
//
// seq columns give "newest first" without relying on clock ties. Labels cascade with their
// character (they mean nothing without its strokes); jobs are history of what the arm did, so
// they outlive it with a NULL character_id.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE characters (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  created_at TEXT NOT NULL,
  image_name TEXT NOT NULL,
  result_json TEXT NOT NULL
);
CREATE TABLE labels (
  seq INTEGER PRIMARY KEY,
  character_id TEXT NOT NULL REFERENCES characters(id) ON DELETE CASCADE,
  stroke INTEGER NOT NULL CHECK (stroke >= 0),
  type TEXT NOT NULL,
  teacher TEXT NOT NULL,
  at TEXT NOT NULL
);
CREATE INDEX labels_by_stroke ON labels(character_id, stroke, seq);
CREATE TABLE jobs (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  character_id TEXT REFERENCES characters(id) ON DELETE SET NULL,
  style TEXT NOT NULL,
  arm TEXT NOT NULL,
  state TEXT NOT NULL,
  progress REAL NOT NULL,
  error TEXT NOT NULL,
  last_acked_line INTEGER NOT NULL,
  plan_json TEXT NOT NULL,
  created_at TEXT NOT NULL,
  updated_at TEXT NOT NULL
);
CREATE INDEX jobs_by_character ON jobs(character_id);
CREATE INDEX jobs_by_state ON jobs(state);
)sql",
    R"sql(
CREATE TABLE gestures (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  style TEXT NOT NULL,
  type TEXT NOT NULL,
  source TEXT NOT NULL,
  samples INTEGER NOT NULL,
  path_json TEXT NOT NULL,
  points_json TEXT NOT NULL,
  created_at TEXT NOT NULL
);
CREATE INDEX gestures_by_style ON gestures(style, type, seq);
CREATE TABLE datasets (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  name TEXT NOT NULL,
  strokes INTEGER NOT NULL,
  content_json TEXT NOT NULL,
  created_at TEXT NOT NULL
);
CREATE TABLE models (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  name TEXT NOT NULL,
  state TEXT NOT NULL,
  progress REAL NOT NULL,
  stage TEXT NOT NULL,
  params_json TEXT NOT NULL,
  report_json TEXT NOT NULL,
  error TEXT NOT NULL,
  created_at TEXT NOT NULL,
  finished_at TEXT NOT NULL
);
CREATE TABLE settings (
  key TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
)sql",
    // How far a job's run got, beyond state and progress: elapsed and remaining time, the
    // stroke the last acknowledged line reached, lines sent (JSON, as the API shows it).
    R"sql(
ALTER TABLE jobs ADD COLUMN run_json TEXT NOT NULL DEFAULT '{}';
)sql",
    // A character's derived files (stroke masks, binary, overlay) in the row's own transaction:
    // one sync per upload instead of one per file. Characters stored before keep theirs on
    // disk, where characterFile() still finds them.
    R"sql(
CREATE TABLE character_files (
  character_id TEXT NOT NULL REFERENCES characters(id) ON DELETE CASCADE,
  name TEXT NOT NULL,
  bytes BLOB NOT NULL,
  PRIMARY KEY (character_id, name)
);
)sql",
};

constexpr int kLatestSchemaVersion = static_cast<int>(std::size(kMigrations));

bool isAlphanumeric(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

/// Empty, or a dot and 1-8 letters or digits: never a path separator.
bool isImageExtension(const std::string& extension) {
  if (extension.empty()) return true;
  if (extension[0] != '.' || extension.size() < 2 || extension.size() > 9) return false;
  for (std::size_t i = 1; i < extension.size(); ++i)
    if (!isAlphanumeric(extension[i])) return false;
  return true;
}

/// A name that stays inside its directory and is not hidden (so never "." or "..").
bool isPlainFileName(const std::string& name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  for (const char c : name)
    if (!isAlphanumeric(c) && c != '.' && c != '_' && c != '-') return false;
  return true;
}

fs::path absoluteDirectory(const fs::path& dir) {
  std::error_code error;
  fs::path absolute = fs::absolute(dir, error);
  if (error)
    throw StoreError(dir.string() + ": cannot resolve the data directory: " + error.message());
  absolute = absolute.lexically_normal();
  // "data/" and "data" are one directory; keep messages and dataDir() free of the slash.
  if (absolute.filename().empty() && absolute.has_parent_path()) absolute = absolute.parent_path();
  return absolute;
}

void removeQuietly(const fs::path& dir) {
  std::error_code ignored;  // best effort: an orphan directory is unreachable without its row
  fs::remove_all(dir, ignored);
}

int clampToZero(int value) { return value < 0 ? 0 : value; }

/// The token in `file`, or nullopt when there is none; refuses a damaged one rather than
/// silently making a new token that would lock out every client.
std::optional<std::string> readToken(const fs::path& file) {
  std::optional<std::string> content = detail::readFileIfExists(file);
  if (!content) return std::nullopt;
  while (!content->empty() && std::isspace(static_cast<unsigned char>(content->back())))
    content->pop_back();
  if (!detail::isLowercaseHex(*content, 2 * kTokenBytes))
    throw StoreError(file.string() +
                     ": the token file does not hold 64 hex characters; delete it to make a "
                     "new token");
  // The token gives control of the arm: keep it from other users even if someone widened it.
  struct stat status {};
  if (::stat(file.c_str(), &status) == 0 && (status.st_mode & 077) != 0)
    ::chmod(file.c_str(), 0600);
  return content;
}

CharacterRow readCharacter(const Statement& row) {
  return {row.text(0), row.text(1), row.text(2), row.text(3)};
}

LabelRow readLabel(const Statement& row) {
  return {row.text(0), static_cast<int>(row.integer(1)), row.text(2), row.text(3), row.text(4)};
}

constexpr const char* kSelectJob =
    "SELECT id, character_id, style, arm, state, progress, error, last_acked_line, plan_json, "
    "created_at, updated_at, run_json FROM jobs ";

JobRow readJob(const Statement& row) {
  JobRow job;
  job.id = row.text(0);
  job.character_id = row.text(1);
  job.style = row.text(2);
  job.arm = row.text(3);
  job.state = storedState(jobStateNamed(row.text(4)), "job " + job.id, row.text(4));
  job.progress = row.real(5);
  job.error = row.text(6);
  job.last_acked_line = static_cast<long>(row.integer(7));
  job.plan_json = row.text(8);
  job.created_at = row.text(9);
  job.updated_at = row.text(10);
  job.run_json = row.text(11);
  return job;
}

}  // namespace

void Store::CloseDatabase::operator()(sqlite3* db) const { sqlite3_close_v2(db); }

Store::Store(const fs::path& data_dir, std::chrono::milliseconds busy_timeout)
    : data_dir_(absoluteDirectory(data_dir)), db_path_(data_dir_ / kDatabaseName) {
  detail::createDirectoriesDurably(data_dir_);
  detail::requireWritableDirectory(data_dir_);
  openDatabase(busy_timeout);
  migrate();
  detail::createDirectoriesDurably(charactersRoot());
}

Store::~Store() = default;

detail::Database Store::database() const { return {db_.get(), db_path_}; }

void Store::openDatabase(std::chrono::milliseconds busy_timeout) {
  sqlite3* handle = nullptr;
  // NOMUTEX: mutex_ already serializes every use of the connection.
  const int code =
      sqlite3_open_v2(db_path_.c_str(), &handle,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  db_.reset(handle);  // a handle comes back even on failure, and must be closed
  if (code != SQLITE_OK) detail::throwSqliteError(database(), code, "open the database");
  sqlite3_extended_result_codes(handle, 1);
  sqlite3_busy_timeout(handle, static_cast<int>(busy_timeout.count()));
  // The first statement reads the file's header: a file that is not a database fails here.
  // WAL lets readers run beside the writer; FULL fsyncs the WAL at every commit, so an
  // acknowledged write survives a power cut too, not only a killed process (NORMAL would not),
  // and writes here are human-paced. Without WAL (a file system lacking shared memory) the
  // rollback journal with FULL is just as durable, so the mode is not insisted on.
  Statement(database(), "PRAGMA journal_mode = WAL", "open the database").step();
  // SQLite quietly opens a file it may not write read-only; say so now, not at the first write.
  if (sqlite3_db_readonly(handle, "main") == 1)
    throw StoreError(db_path_.string() +
                     ": cannot open the database: the file is read-only (check its permissions)");
  detail::execute(database(), "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON",
                  "configure the database");
}

void Store::migrate() {
  const auto db = database();
  const auto refuseNewer = [&](int version) {
    if (version > kLatestSchemaVersion)
      throw StoreError(db_path_.string() + ": cannot open the database: its schema version " +
                       std::to_string(version) + " is newer than this build knows (" +
                       std::to_string(kLatestSchemaVersion) +
                       "); run a newer shufa or use another data directory");
  };
  refuseNewer(schemaVersion());  // before taking the write lock, to say why a newer one fails
  for (;;) {
    Transaction transaction(db, "migrate the schema");
    // Read again under the lock: another process may have migrated meanwhile.
    const int version = schemaVersion();
    refuseNewer(version);
    if (version == kLatestSchemaVersion) return transaction.commit();
    const std::string action = "migrate the schema to version " + std::to_string(version + 1);
    detail::execute(db, kMigrations[version], action);
    // A pragma takes no parameters; the number is ours, never user data.
    detail::execute(db, ("PRAGMA user_version = " + std::to_string(version + 1)).c_str(), action);
    transaction.commit();
  }
}

int Store::schemaVersion() const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), "PRAGMA user_version", "read the schema version");
  return statement.step() ? static_cast<int>(statement.integer(0)) : 0;
}

int Store::latestSchemaVersion() { return kLatestSchemaVersion; }

const fs::path& Store::dataDir() const { return data_dir_; }

fs::path Store::charactersRoot() const { return data_dir_ / kCharactersDirName; }

std::string Store::token(bool* created) {
  std::lock_guard lock(mutex_);
  const fs::path file = data_dir_ / kTokenName;
  bool made = false;
  std::optional<std::string> token = readToken(file);
  if (!token) {
    const std::string fresh = detail::randomHex(kTokenBytes);
    const std::string content = fresh + "\n";
    made = detail::createFileDurably(file, content.data(), content.size(), 0600);
    token = made ? fresh : readToken(file);  // another process may have made it first
    if (!token) throw StoreError(file.string() + ": the token file vanished while it was made");
  }
  if (created) *created = made;
  return *token;
}

fs::path Store::characterDir(const std::string& id) const {
  if (!detail::isLowercaseHex(id, 2 * kIdBytes))
    throw StoreError("not a character id (16 lowercase hex characters): \"" + id + "\"");
  return charactersRoot() / id;
}

std::pair<std::string, fs::path> Store::makeCharacterDir() const {
  // An exclusive mkdir claims the id, so that a collision can never mix two characters' files.
  for (int attempt = 0; attempt < 8; ++attempt) {
    std::string id = detail::randomHex(kIdBytes);
    fs::path dir = characterDir(id);
    if (detail::createDirectoryExclusive(dir)) return {std::move(id), std::move(dir)};
  }
  throw StoreError(charactersRoot().string() + ": cannot find a free character id");
}

std::string Store::addCharacter(const std::vector<unsigned char>& image_bytes,
                                const std::string& extension, const std::string& result_json,
                                const std::map<std::string, std::vector<unsigned char>>& files) {
  if (!isImageExtension(extension))
    throw StoreError("cannot store the character: bad image extension \"" + extension + "\"");
  const std::string image_name = "input" + extension;
  for (const auto& [name, bytes] : files)
    if (!isPlainFileName(name) || name == image_name)
      throw StoreError("cannot store the character: bad file name \"" + name + "\"");

  auto [id, dir] = makeCharacterDir();
  try {
    // The image first and outside the lock (fsyncs are slow); the row and the derived files,
    // committed last in one transaction, are what makes the character exist, so a crash in
    // between leaves only an unreachable directory.
    detail::writeFileDurably(dir / image_name, image_bytes.data(), image_bytes.size());
    detail::syncDirectory(dir);
    detail::syncDirectory(charactersRoot());
    insertCharacterRow(id, image_name, result_json, files);
  } catch (...) {
    removeQuietly(dir);
    throw;
  }
  return id;
}

void Store::insertCharacterRow(const std::string& id, const std::string& image_name,
                               const std::string& result_json,
                               const std::map<std::string, std::vector<unsigned char>>& files) {
  const std::string action = "store the character";
  std::lock_guard lock(mutex_);
  Transaction transaction(database(), action);
  Statement(database(),
            "INSERT INTO characters (id, created_at, image_name, result_json) VALUES (?, ?, ?, ?)",
            action)
      .bindText(1, id)
      .bindText(2, detail::utcNow())
      .bindText(3, image_name)
      .bindText(4, result_json)
      .run();
  for (const auto& [name, bytes] : files) {
    Statement(database(),
              "INSERT INTO character_files (character_id, name, bytes) VALUES (?, ?, ?)", action)
        .bindText(1, id)
        .bindText(2, name)
        .bindBlob(3, bytes)
        .run();
  }
  transaction.commit();
}

std::optional<std::vector<unsigned char>> Store::characterFile(const std::string& id,
                                                               const std::string& name) const {
  if (!detail::isLowercaseHex(id, 2 * kIdBytes) || !isPlainFileName(name)) return std::nullopt;
  {
    std::lock_guard lock(mutex_);
    Statement statement(database(),
                        "SELECT bytes FROM character_files WHERE character_id = ? AND name = ?",
                        "read a character's file");
    statement.bindText(1, id).bindText(2, name);
    if (statement.step()) return statement.blob(0);
  }
  const auto text = detail::readFileIfExists(characterDir(id) / name);
  if (!text) return std::nullopt;
  return std::vector<unsigned char>(text->begin(), text->end());
}

std::optional<CharacterRow> Store::character(const std::string& id) const {
  if (!detail::isLowercaseHex(id, 2 * kIdBytes)) return std::nullopt;
  std::lock_guard lock(mutex_);
  Statement statement(database(),
                      "SELECT id, created_at, image_name, result_json FROM characters WHERE id = ?",
                      "read a character");
  statement.bindText(1, id);
  if (!statement.step()) return std::nullopt;
  return readCharacter(statement);
}

std::vector<CharacterRow> Store::characters(int limit, int offset) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(),
                      "SELECT id, created_at, image_name, result_json FROM characters "
                      "ORDER BY seq DESC LIMIT ? OFFSET ?",
                      "list characters");
  statement.bindInteger(1, clampToZero(limit)).bindInteger(2, clampToZero(offset));
  std::vector<CharacterRow> rows;
  while (statement.step()) rows.push_back(readCharacter(statement));
  return rows;
}

bool Store::deleteCharacter(const std::string& id) {
  if (!detail::isLowercaseHex(id, 2 * kIdBytes)) return false;
  {
    std::lock_guard lock(mutex_);
    Statement(database(), "DELETE FROM characters WHERE id = ?", "delete the character")
        .bindText(1, id)
        .run();
    if (sqlite3_changes(db_.get()) == 0) return false;
  }
  // The row was the truth and is gone; files that fail to go are unreachable, not an error.
  removeQuietly(characterDir(id));
  return true;
}

void Store::requireCharacter(const std::string& id, const std::string& action) const {
  Statement statement(database(), "SELECT 1 FROM characters WHERE id = ?", action);
  statement.bindText(1, id);
  if (!statement.step())
    throw StoreError("cannot " + action + ": there is no character \"" + id + "\"");
}

void Store::addLabel(const LabelRow& label) {
  const std::string action = "store the label";
  if (label.stroke < 0) throw StoreError("cannot " + action + ": the stroke index is negative");
  if (label.type.empty()) throw StoreError("cannot " + action + ": the type is empty");
  std::lock_guard lock(mutex_);
  Transaction transaction(database(), action);
  requireCharacter(label.character_id, action);
  Statement(database(),
            "INSERT INTO labels (character_id, stroke, type, teacher, at) VALUES (?, ?, ?, ?, ?)",
            action)
      .bindText(1, label.character_id)
      .bindInteger(2, label.stroke)
      .bindText(3, label.type)
      .bindText(4, label.teacher)
      .bindText(5, detail::utcNow())
      .run();
  transaction.commit();
}

std::vector<LabelRow> Store::queryLabels(const char* sql, const std::string& character_id) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), sql, "read labels");
  statement.bindText(1, character_id);
  std::vector<LabelRow> rows;
  while (statement.step()) rows.push_back(readLabel(statement));
  return rows;
}

std::vector<LabelRow> Store::labels(const std::string& character_id) const {
  return queryLabels(
      "SELECT character_id, stroke, type, teacher, at FROM labels AS l WHERE character_id = ?1 "
      "AND seq = (SELECT MAX(seq) FROM labels WHERE character_id = ?1 AND stroke = l.stroke) "
      "ORDER BY stroke",
      character_id);
}

std::vector<LabelRow> Store::labelHistory(const std::string& character_id) const {
  return queryLabels(
      "SELECT character_id, stroke, type, teacher, at FROM labels WHERE character_id = ? "
      "ORDER BY seq",
      character_id);
}

std::string Store::addJob(JobRow job) {
  const std::string action = "store the job";
  job.id = detail::randomHex(kIdBytes);
  job.created_at = job.updated_at = detail::utcNow();
  std::lock_guard lock(mutex_);
  Transaction transaction(database(), action);
  if (!job.character_id.empty()) requireCharacter(job.character_id, action);
  Statement(database(),
            "INSERT INTO jobs (id, character_id, style, arm, state, progress, error, "
            "last_acked_line, plan_json, created_at, updated_at) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            action)
      .bindText(1, job.id)
      .bindTextOrNull(2, job.character_id)
      .bindText(3, job.style)
      .bindText(4, job.arm)
      .bindText(5, std::string(nameOf(job.state)))
      .bindReal(6, job.progress)
      .bindText(7, job.error)
      .bindInteger(8, job.last_acked_line)
      .bindText(9, job.plan_json)
      .bindText(10, job.created_at)
      .bindText(11, job.updated_at)
      .run();
  transaction.commit();
  return job.id;
}

void Store::updateJob(const std::string& id, JobState state, double progress,
                      const std::string& error, long last_acked_line, const std::string& run_json) {
  const std::string action = "update the job";
  std::lock_guard lock(mutex_);
  Statement(database(),
            "UPDATE jobs SET state = ?, progress = ?, error = ?, last_acked_line = ?, "
            "updated_at = ?, run_json = ? WHERE id = ?",
            action)
      .bindText(1, std::string(nameOf(state)))
      .bindReal(2, progress)
      .bindText(3, error)
      .bindInteger(4, last_acked_line)
      .bindText(5, detail::utcNow())
      .bindText(6, run_json)
      .bindText(7, id)
      .run();
  if (sqlite3_changes(db_.get()) == 0)
    throw StoreError("cannot " + action + ": there is no job \"" + id + "\"");
}

std::optional<JobRow> Store::job(const std::string& id) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), (std::string(kSelectJob) + "WHERE id = ?").c_str(), "read a job");
  statement.bindText(1, id);
  if (!statement.step()) return std::nullopt;
  return readJob(statement);
}

std::vector<JobRow> Store::jobs(int limit) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), (std::string(kSelectJob) + "ORDER BY seq DESC LIMIT ?").c_str(),
                      "list jobs");
  statement.bindInteger(1, clampToZero(limit));
  std::vector<JobRow> rows;
  while (statement.step()) rows.push_back(readJob(statement));
  return rows;
}

int Store::failInterruptedJobs() {
  std::lock_guard lock(mutex_);
  Statement(database(),
            "UPDATE jobs SET state = 'failed', error = ?, updated_at = ? "
            "WHERE state IN ('running', 'paused')",
            "fail the interrupted jobs")
      .bindText(1, kInterruptedError)
      .bindText(2, detail::utcNow())
      .run();
  return sqlite3_changes(db_.get());
}

}  // namespace shufa::server
