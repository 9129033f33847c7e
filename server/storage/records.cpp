// The store's learning records: gestures, data sets, models, settings, and labels across
// characters. Same rules as store.cpp: one connection behind mutex_, one statement or
// transaction per call.
#include <sqlite3.h>

#include "storage/files.hpp"
#include "storage/sqlite.hpp"
#include "storage/store.hpp"

namespace shufa::server {
using detail::Statement;
using detail::storedState;

namespace {

constexpr std::size_t kRecordIdBytes = 8;  // 16 hex characters, as characters and jobs

GestureRow readGesture(const Statement& row) {
  GestureRow g;
  g.id = row.text(0);
  g.style = row.text(1);
  g.type = row.text(2);
  g.source = row.text(3);
  g.samples = static_cast<int>(row.integer(4));
  g.path_json = row.text(5);
  g.points_json = row.text(6);
  g.created_at = row.text(7);
  return g;
}

ModelRow readModel(const Statement& row) {
  ModelRow m;
  m.id = row.text(0);
  m.name = row.text(1);
  m.state = storedState(modelStateNamed(row.text(2)), "model " + m.id, row.text(2));
  m.progress = row.real(3);
  m.stage = row.text(4);
  m.params_json = row.text(5);
  m.report_json = row.text(6);
  m.error = row.text(7);
  m.created_at = row.text(8);
  m.finished_at = row.text(9);
  return m;
}

constexpr const char* kSelectGesture =
    "SELECT id, style, type, source, samples, path_json, points_json, created_at FROM gestures ";
constexpr const char* kSelectModel =
    "SELECT id, name, state, progress, stage, params_json, report_json, error, created_at, "
    "finished_at FROM models ";

}  // namespace

std::vector<LabelRow> Store::allLabels() const {
  std::lock_guard lock(mutex_);
  Statement statement(database(),
                      "SELECT character_id, stroke, type, teacher, at FROM labels AS l WHERE seq = "
                      "(SELECT MAX(seq) FROM labels WHERE character_id = l.character_id AND "
                      "stroke = l.stroke) ORDER BY character_id, stroke",
                      "read labels");
  std::vector<LabelRow> rows;
  while (statement.step()) {
    rows.push_back({statement.text(0), static_cast<int>(statement.integer(1)), statement.text(2),
                    statement.text(3), statement.text(4)});
  }
  return rows;
}

std::string Store::addGesture(GestureRow gesture) {
  const std::string action = "store the gesture";
  if (gesture.style.empty() || gesture.type.empty())
    throw StoreError("cannot " + action + ": it needs a style and a type");
  gesture.id = detail::randomHex(kRecordIdBytes);
  gesture.created_at = detail::utcNow();
  std::lock_guard lock(mutex_);
  Statement(database(),
            "INSERT INTO gestures (id, style, type, source, samples, path_json, points_json, "
            "created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            action)
      .bindText(1, gesture.id)
      .bindText(2, gesture.style)
      .bindText(3, gesture.type)
      .bindText(4, gesture.source)
      .bindInteger(5, gesture.samples)
      .bindText(6, gesture.path_json)
      .bindText(7, gesture.points_json)
      .bindText(8, gesture.created_at)
      .run();
  return gesture.id;
}

std::optional<GestureRow> Store::gesture(const std::string& id) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), (std::string(kSelectGesture) + "WHERE id = ?").c_str(),
                      "read a gesture");
  statement.bindText(1, id);
  if (!statement.step()) return std::nullopt;
  return readGesture(statement);
}

std::vector<GestureRow> Store::gestures(const std::string& style, int limit) const {
  std::lock_guard lock(mutex_);
  Statement statement(
      database(),
      (std::string(kSelectGesture) + "WHERE ?1 = '' OR style = ?1 ORDER BY seq DESC LIMIT ?2")
          .c_str(),
      "list gestures");
  statement.bindText(1, style).bindInteger(2, limit < 0 ? 0 : limit);
  std::vector<GestureRow> rows;
  while (statement.step()) rows.push_back(readGesture(statement));
  return rows;
}

bool Store::deleteGesture(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement(database(), "DELETE FROM gestures WHERE id = ?", "delete the gesture")
      .bindText(1, id)
      .run();
  return sqlite3_changes(db_.get()) > 0;
}

std::string Store::addDataset(DatasetRow dataset) {
  const std::string action = "store the data set";
  dataset.id = detail::randomHex(kRecordIdBytes);
  dataset.created_at = detail::utcNow();
  std::lock_guard lock(mutex_);
  Statement(database(),
            "INSERT INTO datasets (id, name, strokes, content_json, created_at) "
            "VALUES (?, ?, ?, ?, ?)",
            action)
      .bindText(1, dataset.id)
      .bindText(2, dataset.name)
      .bindInteger(3, dataset.strokes)
      .bindText(4, dataset.content_json)
      .bindText(5, dataset.created_at)
      .run();
  return dataset.id;
}

std::optional<DatasetRow> Store::dataset(const std::string& id) const {
  std::lock_guard lock(mutex_);
  Statement statement(
      database(), "SELECT id, name, strokes, content_json, created_at FROM datasets WHERE id = ?",
      "read a data set");
  statement.bindText(1, id);
  if (!statement.step()) return std::nullopt;
  return DatasetRow{statement.text(0), statement.text(1), static_cast<int>(statement.integer(2)),
                    statement.text(3), statement.text(4)};
}

std::vector<DatasetRow> Store::datasets() const {
  std::lock_guard lock(mutex_);
  Statement statement(database(),
                      "SELECT id, name, strokes, created_at FROM datasets ORDER BY seq DESC",
                      "list data sets");
  std::vector<DatasetRow> rows;
  while (statement.step()) {
    rows.push_back({statement.text(0), statement.text(1), static_cast<int>(statement.integer(2)),
                    "", statement.text(3)});
  }
  return rows;
}

bool Store::deleteDataset(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement(database(), "DELETE FROM datasets WHERE id = ?", "delete the data set")
      .bindText(1, id)
      .run();
  return sqlite3_changes(db_.get()) > 0;
}

std::string Store::addModel(ModelRow model) {
  model.id = detail::randomHex(kRecordIdBytes);
  model.created_at = detail::utcNow();
  std::lock_guard lock(mutex_);
  Statement(database(),
            "INSERT INTO models (id, name, state, progress, stage, params_json, report_json, "
            "error, created_at, finished_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            "store the model")
      .bindText(1, model.id)
      .bindText(2, model.name)
      .bindText(3, std::string(nameOf(model.state)))
      .bindReal(4, model.progress)
      .bindText(5, model.stage)
      .bindText(6, model.params_json)
      .bindText(7, model.report_json)
      .bindText(8, model.error)
      .bindText(9, model.created_at)
      .bindText(10, model.finished_at)
      .run();
  return model.id;
}

void Store::updateModel(const ModelRow& model) {
  const std::string action = "update the model";
  std::lock_guard lock(mutex_);
  Statement(database(),
            "UPDATE models SET state = ?, progress = ?, stage = ?, report_json = ?, error = ?, "
            "finished_at = ? WHERE id = ?",
            action)
      .bindText(1, std::string(nameOf(model.state)))
      .bindReal(2, model.progress)
      .bindText(3, model.stage)
      .bindText(4, model.report_json)
      .bindText(5, model.error)
      .bindText(6, model.finished_at)
      .bindText(7, model.id)
      .run();
  if (sqlite3_changes(db_.get()) == 0)
    throw StoreError("cannot " + action + ": there is no model \"" + model.id + "\"");
}

std::optional<ModelRow> Store::model(const std::string& id) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), (std::string(kSelectModel) + "WHERE id = ?").c_str(),
                      "read a model");
  statement.bindText(1, id);
  if (!statement.step()) return std::nullopt;
  return readModel(statement);
}

std::vector<ModelRow> Store::models(int limit) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), (std::string(kSelectModel) + "ORDER BY seq DESC LIMIT ?").c_str(),
                      "list models");
  statement.bindInteger(1, limit < 0 ? 0 : limit);
  std::vector<ModelRow> rows;
  while (statement.step()) rows.push_back(readModel(statement));
  return rows;
}

int Store::failInterruptedModels() {
  std::lock_guard lock(mutex_);
  Statement(database(),
            "UPDATE models SET state = 'failed', error = 'the server stopped during training', "
            "finished_at = ? WHERE state IN ('queued', 'training')",
            "fail the interrupted models")
      .bindText(1, detail::utcNow())
      .run();
  return sqlite3_changes(db_.get());
}

std::optional<std::string> Store::setting(const std::string& key) const {
  std::lock_guard lock(mutex_);
  Statement statement(database(), "SELECT value FROM settings WHERE key = ?", "read a setting");
  statement.bindText(1, key);
  if (!statement.step()) return std::nullopt;
  return statement.text(0);
}

void Store::setSetting(const std::string& key, const std::string& value) {
  std::lock_guard lock(mutex_);
  Statement(database(),
            "INSERT INTO settings (key, value) VALUES (?, ?) "
            "ON CONFLICT(key) DO UPDATE SET value = excluded.value",
            "store a setting")
      .bindText(1, key)
      .bindText(2, value)
      .run();
}

}  // namespace shufa::server
