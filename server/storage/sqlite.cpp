#include "storage/sqlite.hpp"

#include "storage/store.hpp"

#include <cerrno>

namespace shufa::server::detail {

std::string describeSqliteCode(int code) {
  switch (code & 0xff) {  // the primary code; extended codes refine it
    case SQLITE_FULL:
      return "the disk is full";
    case SQLITE_READONLY:
      return "the database is read-only (file or directory permissions, or a read-only disk)";
    case SQLITE_CORRUPT:
      return "the database file is corrupt";
    case SQLITE_NOTADB:
      return "the file is not a SQLite database";
    case SQLITE_CANTOPEN:
      return "the database file cannot be opened (missing directory or no permission)";
    case SQLITE_IOERR:
      return "the disk reported an I/O error";
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return "the database is locked by another connection";
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return "permission denied";
    case SQLITE_NOMEM:
      return "out of memory";
    case SQLITE_TOOBIG:
      return "the value is too big";
    case SQLITE_CONSTRAINT:
      return "a constraint failed";
    default:
      return sqlite3_errstr(code);
  }
}

void throwSqliteError(const Database& db, int code, const std::string& action) {
  const char* detail = db.handle ? sqlite3_errmsg(db.handle) : sqlite3_errstr(code);
  // SQLite reports ENOSPC as SQLITE_FULL but EFBIG (a file size limit) as an I/O error.
  const int os_error = db.handle ? sqlite3_system_errno(db.handle) : 0;
  const bool full = (code & 0xff) == SQLITE_FULL ||
                    ((code & 0xff) == SQLITE_IOERR &&
                     (os_error == ENOSPC || os_error == EDQUOT || os_error == EFBIG));
  const std::string message = db.file.string() + ": cannot " + action + ": " +
                              (full ? std::string("the disk is full") : describeSqliteCode(code)) +
                              " (SQLite: " + detail + ")";
  if (full) throw StoreFullError(message);
  throw StoreError(message);
}

void execute(const Database& db, const char* sql, const std::string& action) {
  const int code = sqlite3_exec(db.handle, sql, nullptr, nullptr, nullptr);
  if (code != SQLITE_OK) throwSqliteError(db, code, action);
}

Statement::Statement(const Database& db, const char* sql, std::string action)
    : db_(db), action_(std::move(action)) {
  check(sqlite3_prepare_v2(db_.handle, sql, -1, &statement_, nullptr));
}

Statement::~Statement() { sqlite3_finalize(statement_); }

Statement& Statement::bindText(int index, const std::string& value) {
  check(sqlite3_bind_text(statement_, index, value.data(), static_cast<int>(value.size()),
                          SQLITE_TRANSIENT));
  return *this;
}

Statement& Statement::bindTextOrNull(int index, const std::string& value) {
  if (!value.empty()) return bindText(index, value);
  check(sqlite3_bind_null(statement_, index));
  return *this;
}

Statement& Statement::bindInteger(int index, long long value) {
  check(sqlite3_bind_int64(statement_, index, value));
  return *this;
}

Statement& Statement::bindReal(int index, double value) {
  check(sqlite3_bind_double(statement_, index, value));
  return *this;
}

Statement& Statement::bindBlob(int index, const std::vector<unsigned char>& bytes) {
  // An empty blob is a zero-length blob, not NULL: sqlite3_bind_blob with a null pointer binds
  // NULL.
  static const unsigned char kNothing = 0;
  check(sqlite3_bind_blob(statement_, index, bytes.empty() ? &kNothing : bytes.data(),
                          static_cast<int>(bytes.size()), SQLITE_TRANSIENT));
  return *this;
}

bool Statement::step() {
  const int code = sqlite3_step(statement_);
  if (code == SQLITE_ROW) return true;
  if (code == SQLITE_DONE) return false;
  throwSqliteError(db_, code, action_);
}

void Statement::run() {
  while (step()) {
  }
}

std::string Statement::text(int column) const {
  const auto* bytes = sqlite3_column_text(statement_, column);
  if (!bytes) return {};
  return {reinterpret_cast<const char*>(bytes),
          static_cast<std::size_t>(sqlite3_column_bytes(statement_, column))};
}

long long Statement::integer(int column) const { return sqlite3_column_int64(statement_, column); }

double Statement::real(int column) const { return sqlite3_column_double(statement_, column); }

std::vector<unsigned char> Statement::blob(int column) const {
  const auto* bytes = static_cast<const unsigned char*>(sqlite3_column_blob(statement_, column));
  const int size = sqlite3_column_bytes(statement_, column);
  return bytes ? std::vector<unsigned char>(bytes, bytes + size) : std::vector<unsigned char>{};
}

void Statement::check(int code) const {
  if (code != SQLITE_OK) throwSqliteError(db_, code, action_);
}

Transaction::Transaction(const Database& db, std::string action)
    : db_(db), action_(std::move(action)) {
  execute(db_, "BEGIN IMMEDIATE", action_);
}

Transaction::~Transaction() {
  // After a failed COMMIT SQLite may already have rolled back; a second ROLLBACK then fails
  // harmlessly, and a destructor must not throw.
  if (open_) sqlite3_exec(db_.handle, "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  execute(db_, "COMMIT", action_);
  open_ = false;
}

}  // namespace shufa::server::detail
