// The server's storage on a real SQLite file in a temporary directory: schema, durability,
// token, characters and their files, labels, jobs, failures, threads and a killed process.
#include "storage/store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <regex>
#include <set>
#include <thread>

namespace shufa::server {
namespace {
namespace fs = std::filesystem;

using Bytes = std::vector<unsigned char>;

/// A fresh directory per test, removed afterwards (its permissions restored first).
class TempDataDir : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device random;
    root_ = fs::temp_directory_path() /
            ("shufa-storage-test-" + std::to_string(::getpid()) + "-" + std::to_string(random()));
    fs::create_directories(root_);
    data_ = root_ / "data";
  }
  void TearDown() override {
    std::error_code ignored;
    for (const auto& entry : fs::recursive_directory_iterator(root_, ignored))
      fs::permissions(entry.path(), fs::perms::owner_all, fs::perm_options::add, ignored);
    fs::remove_all(root_, ignored);
  }

  fs::path root_;
  fs::path data_;
};

class StorageOpen : public TempDataDir {};
class StorageToken : public TempDataDir {};
class StorageCharacters : public TempDataDir {};
class StorageLabels : public TempDataDir {};
class StorageJobs : public TempDataDir {};
class StorageFailures : public TempDataDir {};
class StorageConcurrency : public TempDataDir {};

Bytes everyByte() {
  Bytes bytes;
  for (int repeat = 0; repeat < 3; ++repeat)
    for (int value = 0; value < 256; ++value) bytes.push_back(static_cast<unsigned char>(value));
  return bytes;
}

Bytes readBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string addSample(Store& store) {
  return store.addCharacter({1, 2, 3}, ".png", R"({"strokes":[]})", {});
}

bool isHexId(const std::string& id) { return std::regex_match(id, std::regex("[0-9a-f]{16}")); }

bool isIsoUtc(const std::string& time) {
  return std::regex_match(time, std::regex(R"(\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3}Z)"));
}

/// Runs SQL on the database file directly, beside or instead of a Store.
void rawExecute(const fs::path& db_file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_file.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);
}

std::string errorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const StoreError& error) {
    return error.what();
  }
  return "";
}

std::size_t entriesIn(const fs::path& dir) {
  return static_cast<std::size_t>(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

// ---------------------------------------------------------------------------------------------
// Opening

TEST_F(StorageOpen, CreatesAndMigratesAFreshDirectory) {
  const fs::path nested = data_ / "deeper" / "still";
  Store store(nested);
  EXPECT_GE(Store::latestSchemaVersion(), 1);
  EXPECT_EQ(store.schemaVersion(), Store::latestSchemaVersion());
  EXPECT_TRUE(store.dataDir().is_absolute());
  EXPECT_TRUE(fs::is_regular_file(nested / "shufa.sqlite3"));
  EXPECT_TRUE(fs::is_directory(nested / "characters"));
  EXPECT_TRUE(store.characters(10, 0).empty());
  EXPECT_TRUE(store.jobs(10).empty());

  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((nested / "shufa.sqlite3").c_str(), &db), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &statement, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(statement), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(statement, 0)), "wal");
  sqlite3_finalize(statement);
  sqlite3_close(db);
}

TEST_F(StorageOpen, ReopenKeepsCharactersLabelsAndJobs) {
  std::string character_id, job_id;
  {
    Store store(data_);
    character_id = addSample(store);
    store.addLabel({character_id, 0, "横", "wang", ""});
    JobRow job;
    job.character_id = character_id;
    job.style = "kai-mean";
    job.arm = "paper-4dof";
    job.plan_json = R"({"lines":3})";
    job_id = store.addJob(job);
  }
  Store store(data_);
  EXPECT_EQ(store.schemaVersion(), Store::latestSchemaVersion());
  ASSERT_TRUE(store.character(character_id));
  EXPECT_EQ(store.character(character_id)->result_json, R"({"strokes":[]})");
  ASSERT_EQ(store.labels(character_id).size(), 1u);
  EXPECT_EQ(store.labels(character_id)[0].type, "横");
  const auto job = store.job(job_id);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->character_id, character_id);
  EXPECT_EQ(job->style, "kai-mean");
  EXPECT_EQ(job->arm, "paper-4dof");
  EXPECT_EQ(job->state, JobState::kPlanned);
  EXPECT_EQ(job->last_acked_line, -1);
  EXPECT_EQ(job->plan_json, R"({"lines":3})");
}

// ---------------------------------------------------------------------------------------------
// Token

TEST_F(StorageToken, IsMadeOnceWithMode0600AndKeptAcrossReopens) {
  std::string first;
  {
    Store store(data_);
    bool created = false;
    first = store.token(&created);
    EXPECT_TRUE(created);
    EXPECT_TRUE(std::regex_match(first, std::regex("[0-9a-f]{64}")));
    EXPECT_EQ(store.token(&created), first);
    EXPECT_FALSE(created);
  }
  struct stat status {};
  ASSERT_EQ(::stat((data_ / "token").c_str(), &status), 0);
  EXPECT_EQ(status.st_mode & 0777, 0600u);

  Store store(data_);
  bool created = true;
  EXPECT_EQ(store.token(&created), first);
  EXPECT_FALSE(created);
  EXPECT_EQ(store.token(), first);
}

TEST_F(StorageToken, ThatIsDamagedIsRefusedNotReplaced) {
  Store store(data_);
  std::ofstream(data_ / "token") << "short";
  EXPECT_NE(errorOf([&] { store.token(); }).find("token"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Characters

TEST_F(StorageCharacters, FilesReadBackByteIdenticalWithTheRow) {
  Store store(data_);
  const Bytes image = everyByte();
  const Bytes overlay = {0x89, 'P', 'N', 'G', 0, 0, 0xff};
  const Bytes stroke = {};
  const std::string json = R"({"strokes":[{"index":0,"type":"点"}]})";
  const std::string id = store.addCharacter(image, ".png", json,
                                            {{"overlay.png", overlay}, {"stroke_000.png", stroke}});

  const fs::path dir = store.characterDir(id);
  EXPECT_EQ(dir, store.dataDir() / "characters" / id);
  EXPECT_EQ(readBytes(dir / "input.png"), image);
  EXPECT_EQ(entriesIn(dir), 1u);  // no temporaries left behind; the rest is in the database
  EXPECT_EQ(store.characterFile(id, "overlay.png"), overlay);
  EXPECT_EQ(store.characterFile(id, "stroke_000.png"), stroke);  // empty, and still there
  EXPECT_FALSE(store.characterFile(id, "stroke_001.png"));
  EXPECT_FALSE(store.characterFile(id, "../token"));
  EXPECT_FALSE(store.characterFile("0123456789abcdef", "overlay.png"));

  const auto row = store.character(id);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->id, id);
  EXPECT_EQ(row->image_name, "input.png");
  EXPECT_EQ(row->result_json, json);
  EXPECT_TRUE(isIsoUtc(row->created_at)) << row->created_at;
}

TEST_F(StorageCharacters, FilesOfCharactersStoredOnDiskStillRead) {
  std::string id;
  {
    Store store(data_);
    id = store.addCharacter({1, 2, 3}, ".png", "{}", {});
  }
  // As a version that kept the derived files beside the image left them.
  std::ofstream(data_ / "characters" / id / "overlay.png", std::ios::binary) << "old overlay";
  Store store(data_);
  const auto overlay = store.characterFile(id, "overlay.png");
  ASSERT_TRUE(overlay);
  EXPECT_EQ(std::string(overlay->begin(), overlay->end()), "old overlay");
  EXPECT_TRUE(store.deleteCharacter(id));
  EXPECT_FALSE(store.characterFile(id, "overlay.png"));
}

TEST_F(StorageCharacters, DeletingACharacterDeletesItsStoredFiles) {
  Store store(data_);
  const std::string id = store.addCharacter({1}, ".png", "{}", {{"overlay.png", {9, 9}}});
  ASSERT_TRUE(store.characterFile(id, "overlay.png"));
  EXPECT_TRUE(store.deleteCharacter(id));
  EXPECT_FALSE(store.characterFile(id, "overlay.png"));
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((data_ / "shufa.sqlite3").c_str(), &db), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM character_files", -1, &statement, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(statement), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(statement, 0), 0);  // the rows went with it (ON DELETE CASCADE)
  sqlite3_finalize(statement);
  sqlite3_close(db);
}

TEST_F(StorageCharacters, IdsAre16HexAndUnique) {
  Store store(data_);
  std::set<std::string> ids;
  for (int i = 0; i < 20; ++i) {
    const std::string id = store.addCharacter({}, "", "{}", {});
    EXPECT_TRUE(isHexId(id)) << id;
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 20u);
  EXPECT_EQ(store.characters(100, 0).size(), 20u);
}

TEST_F(StorageCharacters, DirRefusesIdsThatAreNot16LowercaseHex) {
  Store store(data_);
  for (const std::string bad :
       {"../x", "abc", "", "0123456789ABCDEF", "0123456789abcdeg", "0123456789abcdef0",
        "../../../../etc/", "01234567/9abcdef", "0123456789abcde\n"}) {
    EXPECT_THROW(store.characterDir(bad), StoreError) << bad;
    EXPECT_FALSE(store.character(bad)) << bad;
    EXPECT_FALSE(store.deleteCharacter(bad)) << bad;
  }
  EXPECT_NO_THROW(store.characterDir("0123456789abcdef"));
  EXPECT_FALSE(store.character("0123456789abcdef"));
}

TEST_F(StorageCharacters, RefuseFileNamesThatLeaveTheirDirectory) {
  Store store(data_);
  for (const std::string bad : {"../evil", "a/b", ".hidden", "..", "", "input.png"})
    EXPECT_THROW(store.addCharacter({1}, ".png", "{}", {{bad, {1}}}), StoreError) << bad;
  for (const std::string bad : {"png", "./png", ".p/g", "/../../x", ".toolongext"})
    EXPECT_THROW(store.addCharacter({1}, bad, "{}", {}), StoreError) << bad;
  EXPECT_EQ(entriesIn(data_ / "characters"), 0u);
  EXPECT_TRUE(store.characters(10, 0).empty());
  EXPECT_FALSE(fs::exists(root_ / "evil"));
}

TEST_F(StorageCharacters, ListNewestFirstWithLimitAndOffset) {
  Store store(data_);
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(addSample(store));
  const auto all = store.characters(10, 0);
  ASSERT_EQ(all.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(all[i].id, ids[4 - i]);
  const auto page = store.characters(2, 1);
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0].id, ids[3]);
  EXPECT_EQ(page[1].id, ids[2]);
  EXPECT_TRUE(store.characters(0, 0).empty());
  EXPECT_TRUE(store.characters(-1, 0).empty());
  EXPECT_EQ(store.characters(10, -3).size(), 5u);
}

TEST_F(StorageCharacters, DeleteRemovesLabelsAndFilesAndKeepsJobs) {
  Store store(data_);
  const std::string id = addSample(store);
  const std::string other = addSample(store);
  store.addLabel({id, 0, "横", "", ""});
  store.addLabel({other, 0, "竖", "", ""});
  JobRow job;
  job.character_id = id;
  const std::string job_id = store.addJob(job);

  EXPECT_TRUE(store.deleteCharacter(id));
  EXPECT_FALSE(store.character(id));
  EXPECT_FALSE(fs::exists(store.characterDir(id)));
  EXPECT_TRUE(store.labelHistory(id).empty());
  ASSERT_TRUE(store.job(job_id));
  EXPECT_EQ(store.job(job_id)->character_id, "");
  EXPECT_FALSE(store.deleteCharacter(id));

  EXPECT_TRUE(store.character(other));
  EXPECT_TRUE(fs::exists(store.characterDir(other) / "input.png"));
  EXPECT_EQ(store.labels(other).size(), 1u);
}

// ---------------------------------------------------------------------------------------------
// Labels

TEST_F(StorageLabels, KeepHistoryAndTheLatestPerStrokeWins) {
  Store store(data_);
  const std::string id = addSample(store);
  store.addLabel({id, 1, "竖", "li", ""});
  store.addLabel({id, 0, "横", "li", ""});
  store.addLabel({id, 1, "竖钩", "wang", ""});
  store.addLabel({id, 2, "point", "wang", ""});
  store.addLabel({id, 0, "横折", "zhao", ""});

  const auto latest = store.labels(id);
  ASSERT_EQ(latest.size(), 3u);
  EXPECT_EQ(latest[0].stroke, 0);
  EXPECT_EQ(latest[0].type, "横折");
  EXPECT_EQ(latest[0].teacher, "zhao");
  EXPECT_EQ(latest[1].stroke, 1);
  EXPECT_EQ(latest[1].type, "竖钩");
  EXPECT_EQ(latest[2].stroke, 2);
  EXPECT_EQ(latest[2].type, "point");

  const auto history = store.labelHistory(id);
  ASSERT_EQ(history.size(), 5u);
  const std::vector<std::string> types = {"竖", "横", "竖钩", "point", "横折"};
  for (std::size_t i = 0; i < types.size(); ++i) {
    EXPECT_EQ(history[i].type, types[i]);
    EXPECT_EQ(history[i].character_id, id);
    EXPECT_TRUE(isIsoUtc(history[i].at)) << history[i].at;
  }
  EXPECT_TRUE(store.labels("0123456789abcdef").empty());
}

TEST_F(StorageLabels, RefuseAnUnknownCharacterANegativeStrokeOrNoType) {
  Store store(data_);
  const std::string id = addSample(store);
  EXPECT_NE(errorOf([&] {
              store.addLabel({"0123456789abcdef", 0, "横", "", ""});
            }).find("no character"),
            std::string::npos);
  EXPECT_THROW(store.addLabel({id, -1, "横", "", ""}), StoreError);
  EXPECT_THROW(store.addLabel({id, 0, "", "", ""}), StoreError);
  EXPECT_TRUE(store.labelHistory(id).empty());
}

// ---------------------------------------------------------------------------------------------
// Jobs

TEST_F(StorageJobs, UpdateAndListNewestFirst) {
  Store store(data_);
  const std::string id = addSample(store);
  JobRow job;
  job.character_id = id;
  job.style = "kai-bold";
  const std::string first = store.addJob(job);
  job.character_id.clear();
  const std::string second = store.addJob(job);
  EXPECT_TRUE(isHexId(first));
  EXPECT_NE(first, second);

  store.updateJob(first, JobState::kRunning, 0.25, "", 41);
  const auto updated = store.job(first);
  ASSERT_TRUE(updated);
  EXPECT_EQ(updated->state, JobState::kRunning);
  EXPECT_DOUBLE_EQ(updated->progress, 0.25);
  EXPECT_EQ(updated->last_acked_line, 41);
  EXPECT_EQ(updated->style, "kai-bold");
  EXPECT_TRUE(isIsoUtc(updated->created_at));
  EXPECT_GE(updated->updated_at, updated->created_at);
  EXPECT_EQ(store.job(second)->character_id, "");

  const auto listed = store.jobs(10);
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[0].id, second);
  EXPECT_EQ(listed[1].id, first);
  EXPECT_EQ(store.jobs(1).size(), 1u);

  EXPECT_THROW(store.updateJob("0123456789abcdef", JobState::kDone, 1, "", 0), StoreError);
  EXPECT_FALSE(store.job("0123456789abcdef"));
  job.character_id = "0123456789abcdef";
  EXPECT_THROW(store.addJob(job), StoreError);
  EXPECT_EQ(store.jobs(10).size(), 2u);
}

TEST_F(StorageJobs, FailInterruptedJobsFailsRunningAndPausedOnly) {
  std::map<std::string, std::string> id_by_state;
  {
    Store store(data_);
    for (const std::string state : {"planned", "running", "paused", "done", "failed"}) {
      JobRow job;
      job.state = *jobStateNamed(state);
      id_by_state[state] = store.addJob(job);
    }
  }
  Store store(data_);  // the "restart"
  EXPECT_EQ(store.failInterruptedJobs(), 2);
  EXPECT_EQ(store.job(id_by_state["running"])->state, JobState::kFailed);
  EXPECT_EQ(store.job(id_by_state["running"])->error, "the server stopped during the job");
  EXPECT_EQ(store.job(id_by_state["paused"])->state, JobState::kFailed);
  EXPECT_EQ(store.job(id_by_state["planned"])->state, JobState::kPlanned);
  EXPECT_EQ(store.job(id_by_state["done"])->state, JobState::kDone);
  EXPECT_EQ(store.job(id_by_state["failed"])->error, "");
  EXPECT_EQ(store.failInterruptedJobs(), 0);
}

TEST_F(StorageJobs, StatesAreStoredByNameAndAStrangeNameIsAnError) {
  for (const auto state : {JobState::kPlanned, JobState::kRunning, JobState::kPaused,
                           JobState::kDone, JobState::kFailed, JobState::kCancelled}) {
    EXPECT_EQ(jobStateNamed(nameOf(state)), state);
  }
  for (const auto state : {ModelState::kQueued, ModelState::kTraining, ModelState::kDone,
                           ModelState::kFailed, ModelState::kCancelled}) {
    EXPECT_EQ(modelStateNamed(nameOf(state)), state);
  }
  EXPECT_FALSE(jobStateNamed("Running"));
  EXPECT_FALSE(modelStateNamed(""));
  std::string id;
  {
    Store store(data_);
    JobRow job;
    job.state = JobState::kPaused;
    id = store.addJob(job);
  }
  // What another program finds in the file: the state's name.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((data_ / "shufa.sqlite3").c_str(), &db), SQLITE_OK);
  const auto stateInFile = [&] {
    sqlite3_stmt* statement = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT state FROM jobs", -1, &statement, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_step(statement), SQLITE_ROW);
    std::string text = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
    sqlite3_finalize(statement);
    return text;
  };
  EXPECT_EQ(stateInFile(), "paused");
  ASSERT_EQ(sqlite3_exec(db, "UPDATE jobs SET state = 'napping'", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  Store store(data_);
  try {
    store.job(id);
    ADD_FAILURE() << "an unknown state was read as a state";
  } catch (const StoreError& error) {
    EXPECT_NE(std::string(error.what()).find("unknown state \"napping\""), std::string::npos)
        << error.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Failures

/// Each probe's result, computed as an unprivileged user when this process is root: root
/// writes through any file mode, so a read-only directory stops writes only once it is given
/// up. The probes run in a child that becomes nobody (65534) and sends the results back.
std::vector<std::string> unprivileged(const std::vector<std::function<std::string()>>& probes) {
  if (::geteuid() != 0) {
    std::vector<std::string> results;
    for (const auto& probe : probes) results.push_back(probe());
    return results;
  }
  int channel[2];
  if (::pipe(channel) != 0) return {};
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(channel[0]);
    const bool dropped = ::setgid(65534) == 0 && ::setuid(65534) == 0 && ::geteuid() != 0;
    for (const auto& probe : probes) {
      const std::string result = dropped ? probe() : "could not drop root";
      if (::write(channel[1], result.c_str(), result.size() + 1) < 0) break;
    }
    ::_exit(0);
  }
  ::close(channel[1]);
  std::string bytes;
  char buffer[4096];
  for (ssize_t n; (n = ::read(channel[0], buffer, sizeof buffer)) > 0;) bytes.append(buffer, n);
  ::close(channel[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  std::vector<std::string> results;
  for (size_t start = 0; start < bytes.size();) {
    const size_t end = bytes.find('\0', start);
    results.push_back(bytes.substr(start, end - start));
    start = end + 1;
  }
  return results;
}

TEST_F(StorageFailures, ReadOnlyDataDirectoryIsRefused) {
  { Store store(data_); }
  const fs::path fresh = root_ / "fresh";
  fs::create_directories(fresh);
  // Readable by all, writable by none (nobody included, when the probes run as nobody).
  ASSERT_EQ(::chmod(root_.c_str(), 0755), 0);
  ASSERT_EQ(::chmod(data_.c_str(), 0555), 0);
  ASSERT_EQ(::chmod((data_ / "shufa.sqlite3").c_str(), 0644), 0);
  ASSERT_EQ(::chmod(fresh.c_str(), 0555), 0);
  const auto directories = unprivileged({
      [&] { return errorOf([&] { Store store(data_); }); },
      [&] { return errorOf([&] { Store store(fresh); }); },
      [&] { return errorOf([&] { Store store(fresh / "below"); }); },
  });
  ASSERT_EQ(directories.size(), 3u);
  for (size_t i = 0; i < 2; ++i) {
    const fs::path& dir = i == 0 ? data_ : fresh;
    EXPECT_NE(directories[i].find(dir.string()), std::string::npos) << directories[i];
    EXPECT_NE(directories[i].find("not writable"), std::string::npos) << directories[i];
  }
  EXPECT_NE(directories[2], "");

  // A writable directory holding a database file that is not writable.
  ASSERT_EQ(::chmod(data_.c_str(), 0777), 0);
  ASSERT_EQ(::chmod((data_ / "shufa.sqlite3").c_str(), 0444), 0);
  const auto file = unprivileged({[&] { return errorOf([&] { Store store(data_); }); }});
  ASSERT_EQ(file.size(), 1u);
  EXPECT_NE(file[0].find("shufa.sqlite3"), std::string::npos) << file[0];
  EXPECT_NE(file[0].find("read-only"), std::string::npos) << file[0];
}

TEST_F(StorageFailures, AFileThatIsNotADatabaseIsRefusedByName) {
  fs::create_directories(data_);
  std::ofstream(data_ / "shufa.sqlite3") << std::string(8192, 'x') << "this is no database";
  const std::string message = errorOf([&] { Store store(data_); });
  EXPECT_NE(message.find((data_ / "shufa.sqlite3").string()), std::string::npos) << message;
  EXPECT_NE(message.find("not a SQLite database"), std::string::npos) << message;
}

TEST_F(StorageFailures, ASchemaNewerThanThisBuildIsRefused) {
  { Store store(data_); }
  rawExecute(data_ / "shufa.sqlite3", "PRAGMA user_version = 999");
  const std::string message = errorOf([&] { Store store(data_); });
  EXPECT_NE(message.find("999"), std::string::npos) << message;
  EXPECT_NE(message.find("newer"), std::string::npos) << message;
}

TEST_F(StorageFailures, ADataDirThatIsAFileIsRefused) {
  std::ofstream(root_ / "plain") << "x";
  EXPECT_NE(errorOf([&] { Store store(root_ / "plain"); }).find("plain"), std::string::npos);
}

TEST_F(StorageFailures, AFailedAddLeavesNeitherRowNorFiles) {
  Store store(data_, std::chrono::milliseconds(50));
  // Another connection holds the write lock, so the row cannot commit after the files are on
  // disk: the files must go again.
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open((data_ / "shufa.sqlite3").c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  const std::string message = errorOf([&] {
    store.addCharacter({1, 2}, ".png", "{}", {{"overlay.png", {3}}});
  });
  EXPECT_NE(message.find("locked"), std::string::npos) << message;
  EXPECT_EQ(entriesIn(data_ / "characters"), 0u);
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
  EXPECT_TRUE(store.characters(10, 0).empty());
  EXPECT_TRUE(store.character(addSample(store)));
}

// ---------------------------------------------------------------------------------------------
// Threads and processes

TEST_F(StorageConcurrency, ThreadsAddingCharactersAndLabelsAllLand) {
  Store store(data_);
  constexpr int kThreads = 4, kEach = 50;
  std::vector<std::vector<std::string>> ids(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&store, &ids, t] {
      for (int i = 0; i < kEach; ++i) {
        const std::string id = store.addCharacter(
            {static_cast<unsigned char>(t), static_cast<unsigned char>(i)}, ".png", "{}", {});
        store.addLabel({id, i, "横", "thread" + std::to_string(t), ""});
        store.characters(5, 0);  // readers interleave with writers
        ids[t].push_back(id);
      }
    });
  for (auto& thread : threads) thread.join();

  EXPECT_EQ(store.characters(1000, 0).size(), static_cast<std::size_t>(kThreads * kEach));
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_EQ(ids[t].size(), static_cast<std::size_t>(kEach));
    for (int i = 0; i < kEach; ++i) {
      const auto labels = store.labels(ids[t][i]);
      ASSERT_EQ(labels.size(), 1u);
      EXPECT_EQ(labels[0].stroke, i);
      EXPECT_EQ(labels[0].teacher, "thread" + std::to_string(t));
      EXPECT_EQ(readBytes(store.characterDir(ids[t][i]) / "input.png"),
                (Bytes{static_cast<unsigned char>(t), static_cast<unsigned char>(i)}));
    }
  }
}

TEST_F(StorageConcurrency, AKilledProcessKeepsWhatWasAcknowledged) {
  int pipe_ends[2];
  ASSERT_EQ(::pipe(pipe_ends), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // No destructor runs after _exit: the connection is never closed or checkpointed, as when
    // the server is killed right after answering.
    ::close(pipe_ends[0]);
    try {
      auto* store = new Store(data_);
      const std::string id = store->addCharacter({7, 7, 7}, ".jpg", R"({"k":1})", {});
      store->addLabel({id, 3, "撇", "child", ""});
      const std::string line = id + "\n";
      if (::write(pipe_ends[1], line.data(), line.size()) != static_cast<ssize_t>(line.size()))
        ::_exit(2);
    } catch (...) {
      ::_exit(1);
    }
    ::_exit(0);
  }
  ::close(pipe_ends[1]);
  char buffer[64] = {};
  const ssize_t got = ::read(pipe_ends[0], buffer, sizeof buffer - 1);
  ::close(pipe_ends[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  ASSERT_EQ(got, 17);
  const std::string id(buffer, 16);

  Store store(data_);
  const auto row = store.character(id);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->result_json, R"({"k":1})");
  EXPECT_EQ(readBytes(store.characterDir(id) / "input.jpg"), (Bytes{7, 7, 7}));
  const auto labels = store.labels(id);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_EQ(labels[0].stroke, 3);
  EXPECT_EQ(labels[0].type, "撇");
}

}  // namespace
}  // namespace shufa::server
