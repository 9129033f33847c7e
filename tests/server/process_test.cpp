// The real shufa-server binary as a separate process (SHUFA_SERVER_BINARY) on an ephemeral
// port (--listen 127.0.0.1:0, the port read from its "listening on" line): concurrent uploads,
// kill -9 while uploads and label PUTs are in flight, and a job that the kill interrupts.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server/server_process.hpp"
#include "storage/store.hpp"

#include <httplib.h>  // last: its <resolv.h> breaks Eigen (see server/app.cpp)

extern char** environ;

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using test_support::getJson;
using test_support::kYongPng;
using test_support::readFile;
using test_support::ServerProcess;
using test_support::upload;

const std::vector<std::string> kLabelTypes = {"横", "竖", "撇", "捺", "点"};

/// Reads back a stored character whole: the row, the input image, the overlay and every
/// stroke mask decode, the masks at the input's size.
void expectReadable(httplib::Client& client, const std::string& id) {
  SCOPED_TRACE("character " + id);
  const json character = getJson(client, "/api/characters/" + id);
  ASSERT_TRUE(character.is_object());
  ASSERT_EQ(character["strokes"].size(), 5u) << "永 has 5 strokes (golden test)";
  auto image = client.Get(character["image"].get<std::string>().c_str());
  ASSERT_TRUE(image);
  EXPECT_EQ(image->status, 200);
  EXPECT_EQ(image->body, kYongPng);
  const auto decode = [&](const std::string& url) {
    auto file = client.Get(url.c_str());
    EXPECT_TRUE(file) << url;
    if (!file) return cv::Mat();
    EXPECT_EQ(file->status, 200) << url;
    const std::vector<unsigned char> bytes(file->body.begin(), file->body.end());
    return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  };
  EXPECT_FALSE(decode(character["overlay"].get<std::string>()).empty());
  for (const auto& stroke : character["strokes"]) {
    const cv::Mat mask = decode(stroke["mask"].get<std::string>());
    ASSERT_FALSE(mask.empty()) << stroke["mask"];
    EXPECT_EQ(mask.cols, character["input"]["width"].get<int>());
    EXPECT_EQ(mask.rows, character["input"]["height"].get<int>());
    EXPECT_GT(cv::countNonZero(mask), 0) << stroke["mask"];
  }
}

std::set<std::string> listedIds(httplib::Client& client) {
  std::set<std::string> ids;
  const json list = getJson(client, "/api/characters?limit=500");
  for (const auto& row : list["characters"]) ids.insert(row["id"].get<std::string>());
  return ids;
}

class ProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("shufa-process-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);  // kept for a look when something failed
  }
  fs::path data() const { return dir_ / "data"; }
  fs::path log(int n) const { return dir_ / ("server-" + std::to_string(n) + ".log"); }
  fs::path dir_;
};

// An installed image (docker/Dockerfile) keeps the web UI and the built-in arms outside the
// source tree: the environment points the server at them.
TEST_F(ProcessTest, EnvironmentMovesTheWebFilesAndTheBuiltinArms) {
  const fs::path web = dir_ / "web", arms = dir_ / "arms";
  fs::create_directories(web);
  fs::create_directories(arms);
  std::ofstream(web / "index.html") << "<title>moved web</title>";
  json arm = json::parse(readFile(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json"));
  arm["name"] = "moved-arm";
  std::ofstream(arms / "moved-arm.json") << arm.dump();
  ServerProcess server(data(), log(0), 0, true, "127.0.0.1:0",
                       {"SHUFA_WEB_DIR=" + web.string(), "SHUFA_ARMS_BUILTIN=" + arms.string()});
  auto client = server.client();
  auto page = client->Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->body, "<title>moved web</title>");
  const json list = getJson(*client, "/api/arms");
  ASSERT_EQ(list["arms"].size(), 1u) << list.dump();
  EXPECT_EQ(list["arms"][0]["name"], "moved-arm");
  EXPECT_EQ(list["arms"][0]["builtin"], true);
  EXPECT_EQ(getJson(*client, "/api/arms/paper-4dof", 404)["error"].is_string(), true);
  EXPECT_EQ(server.terminate(), 0);
}

TEST_F(ProcessTest, ConcurrentUploadsAreAllStored) {
  ServerProcess server(data(), log(1), 0);
  constexpr int kClients = 8;
  std::vector<int> status(kClients, 0);
  std::vector<std::string> ids(kClients);
  std::vector<std::thread> threads;
  for (int i = 0; i < kClients; ++i) {
    threads.emplace_back([&, i] {
      auto client = server.client();
      auto result = upload(*client, kYongPng);
      if (!result) return;
      status[i] = result->status;
      const json body = json::parse(result->body, nullptr, false);
      if (body.is_object() && body["id"].is_string()) ids[i] = body["id"];
    });
  }
  for (auto& thread : threads) thread.join();
  for (int i = 0; i < kClients; ++i) EXPECT_EQ(status[i], 201) << "client " << i;
  const std::set<std::string> distinct(ids.begin(), ids.end());
  EXPECT_EQ(distinct.size(), static_cast<size_t>(kClients));
  EXPECT_EQ(distinct.count(""), 0u);
  auto client = server.client();
  const std::set<std::string> listed = listedIds(*client);
  EXPECT_EQ(listed, distinct);
  for (const auto& id : distinct)
    if (!id.empty()) expectReadable(*client, id);
  EXPECT_TRUE(server.problems().empty()) << server.problems().front();
  EXPECT_EQ(server.terminate(), 0);
}

TEST_F(ProcessTest, KillNineLosesNothingAcknowledged) {
  auto first = std::make_unique<ServerProcess>(data(), log(1), 0);
  // Two characters to label, made before the load.
  std::vector<std::string> labelled;
  {
    auto client = first->client();
    for (int i = 0; i < 2; ++i) {
      auto result = upload(*client, kYongPng);
      ASSERT_TRUE(result);
      ASSERT_EQ(result->status, 201) << result->body;
      labelled.push_back(json::parse(result->body)["id"]);
    }
  }

  struct Label {
    int n = -1;  // sequence number: teacher "w<worker>-n<n>", type kLabelTypes[n % 5]
    std::string type, teacher;
  };
  // Per labelling worker: the last label acknowledged and the last sent, for each stroke;
  // every acknowledged one.
  struct LabelLog {
    std::map<int, Label> acked_last, sent_last;
    std::vector<std::pair<int, Label>> acked;
  };
  constexpr int kUploaders = 4, kLabellers = 2;
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::vector<std::string> acked_uploads;
  int cut_requests = 0;  // requests that got no answer: in flight at the kill
  std::vector<LabelLog> label_logs(kLabellers);
  std::vector<std::thread> threads;
  for (int w = 0; w < kUploaders; ++w) {
    threads.emplace_back([&] {
      auto client = first->client();
      while (!stop) {
        auto result = upload(*client, kYongPng);
        std::lock_guard lock(mutex);
        if (!result) {
          ++cut_requests;
          return;
        }
        if (result->status / 100 == 2) acked_uploads.push_back(json::parse(result->body)["id"]);
      }
    });
  }
  for (int w = 0; w < kLabellers; ++w) {
    threads.emplace_back([&, w] {
      auto client = first->client();
      const std::string path_base = "/api/characters/" + labelled[w] + "/strokes/";
      for (int n = 0; !stop; ++n) {
        const int stroke = n % 5;
        std::string teacher = "w";  // (+ on a literal: a GCC 12 -Wrestrict false positive)
        teacher.append(std::to_string(w)).append("-n").append(std::to_string(n));
        Label label{n, kLabelTypes[n % kLabelTypes.size()], teacher};
        {
          std::lock_guard lock(mutex);
          label_logs[w].sent_last[stroke] = label;
        }
        const json body = {{"type", label.type}, {"teacher", label.teacher}};
        auto result = client->Put((path_base + std::to_string(stroke) + "/label").c_str(),
                                  body.dump(), "application/json");
        std::lock_guard lock(mutex);
        if (!result) {
          ++cut_requests;
          return;
        }
        if (result->status / 100 == 2) {
          label_logs[w].acked_last[stroke] = label;
          label_logs[w].acked.emplace_back(stroke, label);
        }
      }
    });
  }
  // Load until enough has been acknowledged (0.5 s at least, 20 s at most: a loaded machine
  // is slower), then the kill, with every worker in the middle of a request.
  const auto load_start = Clock::now();
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::lock_guard lock(mutex);
    bool enough =
        acked_uploads.size() >= 8 && Clock::now() - load_start > std::chrono::milliseconds(500);
    for (const auto& log : label_logs) enough = enough && log.acked.size() >= 10;
    if (enough || Clock::now() - load_start > std::chrono::seconds(20)) break;
  }
  first->kill9();
  stop = true;
  for (auto& thread : threads) thread.join();
  first.reset();

  // The load really ran, and the kill cut requests in flight.
  ASSERT_GE(acked_uploads.size(), 8u) << "too few uploads before the kill to test anything";
  for (const auto& log : label_logs) ASSERT_GE(log.acked.size(), 10u);
  EXPECT_GE(cut_requests, 1);
  // The database as the kill left it is whole (WAL recovery included).
  EXPECT_EQ(test_support::integrityCheck(data() / "shufa.sqlite3"), "ok");

  ServerProcess second(data(), log(2), 0);
  EXPECT_EQ(second.output().find("access token"), std::string::npos)
      << "the restart made a new token: " << second.output();
  auto client = second.client();
  EXPECT_EQ(getJson(*client, "/api/health")["ok"], true);
  const std::set<std::string> listed = listedIds(*client);
  for (const auto& id : acked_uploads) EXPECT_EQ(listed.count(id), 1u) << id << " was lost";
  // Every listed character (acknowledged or committed just before the kill) is whole.
  for (const auto& id : listed) expectReadable(*client, id);
  // Each stroke shows the last acknowledged label, or one sent after it (in flight at the
  // kill, committed but not answered).
  for (int w = 0; w < kLabellers; ++w) {
    const json character = getJson(*client, "/api/characters/" + labelled[w]);
    for (const auto& [stroke, acked] : label_logs[w].acked_last) {
      SCOPED_TRACE("worker " + std::to_string(w) + " stroke " + std::to_string(stroke));
      const json& teacher = character["strokes"][stroke]["teacher"];
      ASSERT_TRUE(teacher.is_object()) << teacher;
      const std::string name = teacher["teacher"];
      const int n = std::stoi(name.substr(name.find("-n") + 2));
      EXPECT_GE(n, acked.n) << "an acknowledged label was lost: shows " << name;
      EXPECT_LE(n, label_logs[w].sent_last[stroke].n);
      EXPECT_EQ(teacher["type"], kLabelTypes[n % kLabelTypes.size()]);
    }
  }
  EXPECT_TRUE(second.problems().empty()) << second.problems().front();
  EXPECT_TRUE(second.running());
  EXPECT_EQ(second.terminate(), 0);

  // The whole history in the database: every acknowledged label, as it was sent.
  Store store(data());
  for (int w = 0; w < kLabellers; ++w) {
    std::set<std::tuple<int, std::string, std::string>> history;
    for (const auto& row : store.labelHistory(labelled[w]))
      history.emplace(row.stroke, row.type, row.teacher);
    for (const auto& [stroke, label] : label_logs[w].acked)
      EXPECT_EQ(history.count({stroke, label.type, label.teacher}), 1u)
          << "lost: stroke " << stroke << " " << label.teacher;
  }
}

TEST_F(ProcessTest, JobRunningAtTheKillIsFailedAfterRestart) {
  std::string job_id;
  long lines = 0;
  {
    ServerProcess first(data(), log(1), 1);  // real time: 永 takes about 7 s to write
    auto client = first.client();
    auto result = upload(*client, kYongPng);
    ASSERT_TRUE(result);
    ASSERT_EQ(result->status, 201) << result->body;
    const std::string id = json::parse(result->body)["id"];
    auto planned = client->Post("/api/jobs", json{{"character", id}}.dump(), "application/json");
    ASSERT_TRUE(planned);
    ASSERT_EQ(planned->status, 201) << planned->body;
    job_id = json::parse(planned->body)["id"];
    lines = json::parse(planned->body)["lines"];
    auto dispatched =
        client->Post(("/api/jobs/" + job_id + "/dispatch").c_str(), "{}", "application/json");
    ASSERT_TRUE(dispatched);
    ASSERT_EQ(dispatched->status, 202) << dispatched->body;
    // Wait until lines are acknowledged, so that the kill lands mid-job.
    json job;
    const auto deadline = Clock::now() + std::chrono::seconds(15);
    while (Clock::now() < deadline) {
      job = getJson(*client, "/api/jobs/" + job_id);
      if (job.value("last_acked_line", -1L) >= 10) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(job["state"], "running") << job;
    ASSERT_GE(job["last_acked_line"].get<long>(), 10) << job;
    ASSERT_LT(job["last_acked_line"].get<long>() + 1, lines) << "the job ended before the kill";
    first.kill9();
  }
  // The database as the killed server left it: still running (the restart must change it).
  {
    Store store(data());
    const auto left = store.job(job_id);
    ASSERT_TRUE(left);
    EXPECT_EQ(left->state, JobState::kRunning);
  }
  ServerProcess second(data(), log(2), 0);
  auto client = second.client();
  const json job = getJson(*client, "/api/jobs/" + job_id);
  EXPECT_EQ(job["state"], "failed") << job;
  EXPECT_NE(job["error"].get<std::string>().find("stopped during the job"), std::string::npos)
      << job["error"];
  EXPECT_LT(job["progress"].get<double>(), 1.0);
  bool listed_failed = false;
  const json jobs = getJson(*client, "/api/jobs");
  for (const auto& row : jobs["jobs"])
    if (row["id"] == job_id) listed_failed = row["state"] == "failed";
  EXPECT_TRUE(listed_failed) << jobs.dump().substr(0, 2000);
  // The restarted server writes: a new job on the same character runs to the end.
  auto planned =
      client->Post("/api/jobs", json{{"character", job["character"]}}.dump(), "application/json");
  ASSERT_TRUE(planned);
  ASSERT_EQ(planned->status, 201) << planned->body;
  const std::string next = json::parse(planned->body)["id"];
  auto dispatched =
      client->Post(("/api/jobs/" + next + "/dispatch").c_str(), "{}", "application/json");
  ASSERT_TRUE(dispatched);
  ASSERT_EQ(dispatched->status, 202) << dispatched->body;
  json done;
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < deadline) {
    done = getJson(*client, "/api/jobs/" + next);
    if (done.value("state", "") != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(done["state"], "done") << done;
  EXPECT_TRUE(second.problems().empty()) << second.problems().front();
  EXPECT_EQ(second.terminate(), 0);
}

// A path that decodes to a newline (and NUL, and spaces) cannot forge a log line.
TEST_F(ProcessTest, TheLogCannotBeForgedThroughThePath) {
  ServerProcess server(data(), log(1), 0);
  auto client = server.client();
  auto forged = client->Get("/api/x%0aPOST%20/api/stop%20200%00");
  ASSERT_TRUE(forged);
  EXPECT_EQ(forged->status, 400);           // a path holding NUL is refused
  ASSERT_TRUE(client->Get("/api/health"));  // the line before it has been written by now
  EXPECT_EQ(server.terminate(), 0);
  std::istringstream lines(readFile(log(1)));
  bool escaped = false;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_NE(line.rfind("POST /api/stop", 0), 0u) << "a forged line: " << line;  // none sent
    EXPECT_EQ(line.find('\0'), std::string::npos) << "a NUL reached the log";
    escaped |= line == "GET /api/x\\x0aPOST\\x20/api/stop\\x20200\\x00 400";
  }
  EXPECT_TRUE(escaped) << readFile(log(1));
}

// `shufa-server > log` must not leave the token in a file others may read, and the data
// directory is the user's alone.
TEST_F(ProcessTest, TheTokenIsNotPrintedToAFileAndTheDataIsPrivate) {
  fs::create_directories(data());
  fs::permissions(data(), fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                              fs::perms::others_read | fs::perms::others_exec);  // 0755, as before
  ServerProcess server(data(), log(1), 0);
  auto client = server.client();
  httplib::MultipartFormDataItems items = {{"image", kYongPng, "yong.png", "image/png"}};
  std::string token = readFile(data() / "token");
  if (!token.empty() && token.back() == '\n') token.pop_back();
  ASSERT_EQ(token.size(), 64u);
  auto uploaded = client->Post("/api/characters", {{"Authorization", "Bearer " + token}}, items);
  ASSERT_TRUE(uploaded);
  EXPECT_EQ(uploaded->status, 201);
  EXPECT_EQ(server.output().find(token), std::string::npos) << "the token went to a pipe";
  EXPECT_NE(server.output().find("a new access token is in"), std::string::npos) << server.output();
  const auto mode = [](const fs::path& path) {
    return fs::status(path).permissions() & fs::perms::all;
  };
  EXPECT_EQ(mode(data()), fs::perms::owner_all);
  const fs::perms file_mode = fs::perms::owner_read | fs::perms::owner_write;
  EXPECT_EQ(mode(data() / "shufa.sqlite3"), file_mode);
  EXPECT_EQ(mode(data() / "token"), file_mode);
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(data())) {
    if (entry.is_directory()) {
      EXPECT_EQ(mode(entry.path()) & (fs::perms::group_all | fs::perms::others_all),
                fs::perms::none)
          << entry.path();
    } else if (entry.is_regular_file()) {
      ++files;
      EXPECT_EQ(mode(entry.path()) & (fs::perms::group_all | fs::perms::others_all),
                fs::perms::none)
          << entry.path();
    }
  }
  EXPECT_GE(files,
            3);  // the database, the token, the character's image (masks are in the database)
}

}  // namespace
}  // namespace shufa::server
