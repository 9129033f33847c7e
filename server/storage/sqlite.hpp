// Internal to the store: small RAII wrappers over the SQLite C API that turn every failure
// into a StoreError naming the database file, the action and the cause. Not thread-safe: the
// store calls them with its mutex held.
#pragma once

#include <sqlite3.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "storage/store.hpp"

namespace shufa::server::detail {

/// A connection and the file it is on, for messages.
struct Database {
  sqlite3* handle = nullptr;
  std::filesystem::path file;
};

/// The cause of an SQLite result code in words a person can act on.
std::string describeSqliteCode(int code);

/// Throws StoreError: "<file>: cannot <action>: <cause> (SQLite: <message>)".
[[noreturn]] void throwSqliteError(const Database& db, int code, const std::string& action);

/// Runs constant SQL (several statements allowed; never user data).
void execute(const Database& db, const char* sql, const std::string& action);

/// One prepared statement; parameters are 1-based, columns 0-based.
class Statement {
 public:
  Statement(const Database& db, const char* sql, std::string action);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bindText(int index, const std::string& value);
  /// Binds NULL for an empty string (optional references such as a job's character).
  Statement& bindTextOrNull(int index, const std::string& value);
  Statement& bindInteger(int index, long long value);
  Statement& bindReal(int index, double value);
  Statement& bindBlob(int index, const std::vector<unsigned char>& bytes);

  /// Steps once: true when a row is ready, false when the statement is done.
  bool step();
  /// Steps to the end; for statements that return no rows.
  void run();

  /// A text column; "" for NULL.
  std::string text(int column) const;
  long long integer(int column) const;
  double real(int column) const;
  std::vector<unsigned char> blob(int column) const;

 private:
  void check(int code) const;

  Database db_;
  std::string action_;
  sqlite3_stmt* statement_ = nullptr;
};

/// BEGIN IMMEDIATE: takes the write lock up front, so that busy_timeout covers the wait and a
/// read-then-write transaction cannot fail halfway on an upgrade. Rolls back unless committed.
class Transaction {
 public:
  Transaction(const Database& db, std::string action);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database db_;
  std::string action_;
  bool open_ = true;
};

/// A state read back from the database; StoreError when its text names none, so that a row
/// written by something else is reported rather than taken for another state.
template <typename State>
State storedState(const std::optional<State>& state, const std::string& row,
                  const std::string& text) {
  if (!state) throw StoreError(row + " has an unknown state \"" + text + "\"");
  return *state;
}

}  // namespace shufa::server::detail
