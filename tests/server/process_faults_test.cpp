// Faults of the real shufa-server process and its data directory: SIGKILL during a model
// training, a full disk (a small tmpfs), a read-only data directory (a read-only bind
// mount), both in a private mount namespace; the token kept out of the access log; the
// listening socket (backlog, no second server on the port). docs/reliability.md lists what
// each shows.
#include <sched.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/server_process.hpp"

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test_support::getJson;
using test_support::integrityCheck;
using test_support::kYongPng;
using test_support::readFile;
using test_support::runServerToExit;
using test_support::ServerProcess;
using test_support::upload;
using namespace std::chrono_literals;

json bodyOf(const httplib::Result& result) {
  return result ? json::parse(result->body, nullptr, false) : json();
}

int putLabel(httplib::Client& client, const std::string& character, int stroke,
             const std::string& type) {
  auto result = client.Put(
      ("/api/characters/" + character + "/strokes/" + std::to_string(stroke) + "/label").c_str(),
      json{{"type", type}}.dump(), "application/json");
  return result ? result->status : 0;
}

/// A private mount namespace for this test process (gtest runs each test in its own
/// process under ctest), so that its mounts are seen by it and its children only. The
/// reason when there is none (not root, no CAP_SYS_ADMIN, a container without it).
std::string enterPrivateMountNamespace() {
  if (::unshare(CLONE_NEWNS) != 0)
    return std::string("unshare(CLONE_NEWNS) failed: ") + std::strerror(errno) +
           " (needs root or CAP_SYS_ADMIN, and a single-threaded process)";
  if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
    return std::string("cannot make / private: ") + std::strerror(errno);
  return {};
}

/// Unmounts on scope exit, so that the fixture can remove the directory.
struct Mounted {
  fs::path path;
  ~Mounted() { ::umount2(path.c_str(), MNT_DETACH); }
};

class ProcessFaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("shufa-process-faults-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  fs::path log(int n) const { return dir_ / ("server-" + std::to_string(n) + ".log"); }
  fs::path dir_;
};

TEST_F(ProcessFaultTest, KillDuringTrainingFailsTheModelAndLosesNothingElse) {
  const fs::path data = dir_ / "data";
  std::string character, model;
  {
    ServerProcess server(data, log(1), 0);
    auto client = server.client();
    const auto uploaded = upload(*client, kYongPng);
    ASSERT_TRUE(uploaded && uploaded->status == 201);
    character = bodyOf(uploaded)["id"];
    ASSERT_EQ(putLabel(*client, character, 0, "横"), 200);
    ASSERT_EQ(putLabel(*client, character, 1, "竖"), 200);
    // On the corpus (32,000 strokes): the final solve takes minutes, so the kill lands in it.
    auto started =
        client->Post("/api/models", R"({"base": "corpus", "folds": 0})", "application/json");
    ASSERT_TRUE(started && started->status == 202) << (started ? started->body : "");
    model = bodyOf(started)["id"];
    json status = json::object();
    const auto deadline = std::chrono::steady_clock::now() + 120s;
    while (std::chrono::steady_clock::now() < deadline) {
      status = getJson(*client, "/api/models/" + model);
      if (!status.is_object()) break;
      const std::string stage =
          status["stage"].is_string() ? status["stage"].get<std::string>() : "";
      const std::string state = status.value("state", "");
      if (stage.find("training the final model") != std::string::npos ||
          (state != "training" && state != "queued"))
        break;
      std::this_thread::sleep_for(100ms);
    }
    ASSERT_EQ(status["state"], "training") << status;
    EXPECT_NE(status["stage"].get<std::string>().find("training the final model"),
              std::string::npos)
        << status;
    // A label written while it trains: acknowledged, so it must survive the kill.
    ASSERT_EQ(putLabel(*client, character, 2, "撇"), 200);
    server.kill9();
  }
  EXPECT_EQ(integrityCheck(data / "shufa.sqlite3"), "ok");
  EXPECT_FALSE(fs::exists(data / "models" / (model + ".model"))) << "a model file from a kill";

  ServerProcess restarted(data, log(2), 0);
  auto client = restarted.client();
  const json failed = getJson(*client, "/api/models/" + model);
  EXPECT_EQ(failed["state"], "failed");
  EXPECT_EQ(failed["error"], "the server stopped during training");
  EXPECT_FALSE(failed["finished_at"].get<std::string>().empty());
  auto activate =
      client->Post(("/api/models/" + model + "/activate").c_str(), "{}", "application/json");
  ASSERT_TRUE(activate);
  EXPECT_EQ(activate->status, 409);
  EXPECT_EQ(getJson(*client, "/api/models")["active"], "default");
  // Everything acknowledged before and during the training is there.
  const json stored = getJson(*client, "/api/characters/" + character);
  ASSERT_EQ(stored["strokes"].size(), 5u);
  EXPECT_EQ(stored["strokes"][0]["teacher"]["type"], "横");
  EXPECT_EQ(stored["strokes"][1]["teacher"]["type"], "竖");
  EXPECT_EQ(stored["strokes"][2]["teacher"]["type"], "撇");
  auto image = client->Get(stored["image"].get<std::string>().c_str());
  ASSERT_TRUE(image);
  EXPECT_EQ(image->body, kYongPng);
  // A new training runs to the end.
  auto again = client->Post("/api/models", R"({"base": "none", "folds": 0})", "application/json");
  ASSERT_TRUE(again && again->status == 202) << (again ? again->body : "");
  const std::string next = bodyOf(again)["id"];
  json done = json::object();
  for (int i = 0; i < 600 && done.value("state", "") != "done"; ++i) {
    std::this_thread::sleep_for(100ms);
    done = getJson(*client, "/api/models/" + next);
  }
  EXPECT_EQ(done["state"], "done") << done;
}

TEST_F(ProcessFaultTest, FullDiskRefusesWritesClearlyAndKeepsServingReads) {
  if (const std::string why = enterPrivateMountNamespace(); !why.empty()) GTEST_SKIP() << why;
  const fs::path disk = dir_ / "disk";
  fs::create_directories(disk);
  if (::mount("tmpfs", disk.c_str(), "tmpfs", 0, "size=16m") != 0)
    GTEST_SKIP() << "cannot mount a 16 MiB tmpfs: " << std::strerror(errno);
  Mounted mounted{disk};
  const fs::path data = disk / "data";

  auto server = std::make_unique<ServerProcess>(data, log(1), 0);
  auto client = server->client();
  const auto first = upload(*client, kYongPng);
  ASSERT_TRUE(first && first->status == 201);
  const std::string character = bodyOf(first)["id"];
  ASSERT_EQ(putLabel(*client, character, 0, "横"), 200);

  // Fill the disk to the last byte.
  {
    std::FILE* filler = std::fopen((disk / "filler").c_str(), "wb");
    ASSERT_TRUE(filler);
    std::setvbuf(filler, nullptr, _IONBF, 0);
    const std::string block(64 << 10, 'x');
    while (std::fwrite(block.data(), 1, block.size(), filler) == block.size()) {
    }
    while (std::fwrite("x", 1, 1, filler) == 1) {
    }
    std::fclose(filler);
  }

  // Writes: refused with 507 and a reason that says the disk is full.
  const auto refused = upload(*client, kYongPng);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 507) << refused->body;
  const std::string why = bodyOf(refused).value("error", "");
  EXPECT_TRUE(why.find("full") != std::string::npos ||
              why.find("No space left") != std::string::npos)
      << why;
  // The server's own paths stay in its log.
  EXPECT_EQ(why.find(disk.string()), std::string::npos) << why;
  // A label goes to the database: it fits in the WAL's existing pages, or is refused the same
  // way; either way the answer is true (checked after the restart).
  std::map<int, std::string> acked_labels = {{0, "横"}};
  const std::vector<std::string> types = {"竖", "撇", "捺", "点"};
  int refused_labels = 0;
  for (int stroke = 1; stroke <= 4; ++stroke) {
    const int status = putLabel(*client, character, stroke, types[stroke - 1]);
    EXPECT_TRUE(status == 200 || status == 507) << status;
    if (status == 200) acked_labels[stroke] = types[stroke - 1];
    refused_labels += status == 507;
  }
  std::cout << "labels refused on the full disk: " << refused_labels << " of 4\n";
  if (refused_labels > 0) {
    auto label = client->Put(("/api/characters/" + character + "/strokes/4/label").c_str(),
                             R"({"type": "点"})", "application/json");
    ASSERT_TRUE(label);
    if (label->status == 507) {
      EXPECT_NE(bodyOf(label)["error"].get<std::string>().find("the disk is full"),
                std::string::npos)
          << label->body;
    } else {
      EXPECT_EQ(label->status, 200);
      acked_labels[4] = "点";
    }
  }
  // Reads: served as before.
  const json stored = getJson(*client, "/api/characters/" + character);
  EXPECT_EQ(stored["strokes"].size(), 5u);
  auto image = client->Get(stored["image"].get<std::string>().c_str());
  ASSERT_TRUE(image);
  EXPECT_EQ(image->body, kYongPng);
  EXPECT_EQ(getJson(*client, "/api/characters")["characters"].size(), 1u);
  EXPECT_EQ(getJson(*client, "/api/health")["ok"], true);
  EXPECT_TRUE(server->running());

  // Room again: writes work without a restart.
  fs::remove(disk / "filler");
  const auto later = upload(*client, kYongPng);
  ASSERT_TRUE(later);
  EXPECT_EQ(later->status, 201) << later->body;
  const std::string second = bodyOf(later).value("id", "");
  server->kill9();
  server.reset();
  EXPECT_EQ(integrityCheck(data / "shufa.sqlite3"), "ok");

  // Nothing acknowledged was lost; nothing refused left a half-stored character.
  ServerProcess restarted(data, log(2), 0);
  auto after = restarted.client();
  const json list = getJson(*after, "/api/characters");
  ASSERT_EQ(list["characters"].size(), second.empty() ? 1u : 2u) << list;
  const json reread = getJson(*after, "/api/characters/" + character);
  for (const auto& [stroke, type] : acked_labels)
    EXPECT_EQ(reread["strokes"][stroke]["teacher"]["type"], type) << stroke;
  size_t character_dirs = 0;
  for (const auto& entry : fs::directory_iterator(data / "characters"))
    character_dirs += entry.is_directory();
  EXPECT_EQ(character_dirs, list["characters"].size());
}

TEST_F(ProcessFaultTest, ReadOnlyDataDirectoryStopsTheStartWithOneClearLine) {
  if (const std::string why = enterPrivateMountNamespace(); !why.empty()) GTEST_SKIP() << why;
  const fs::path data = dir_ / "data";
  {
    ServerProcess server(data, log(1), 0);
    auto client = server.client();
    const auto uploaded = upload(*client, kYongPng);
    ASSERT_TRUE(uploaded && uploaded->status == 201);
    EXPECT_EQ(server.terminate(), 0);
  }
  // As root, permissions do not stop writes: a read-only bind mount does.
  if (::mount(data.c_str(), data.c_str(), nullptr, MS_BIND, nullptr) != 0)
    GTEST_SKIP() << "cannot bind-mount: " << std::strerror(errno);
  Mounted mounted{data};
  if (::mount(nullptr, data.c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr) != 0)
    GTEST_SKIP() << "cannot make the bind mount read-only: " << std::strerror(errno);

  const int code =
      runServerToExit({"--listen", "127.0.0.1:0", "--data", data.string(), "--no-auth"}, log(2));
  EXPECT_EQ(code, 1);
  const std::string output = readFile(log(2));
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 1) << output;
  EXPECT_EQ(output.rfind("shufa-server: ", 0), 0u) << output;
  EXPECT_NE(output.find(data.string()), std::string::npos) << output;
  EXPECT_NE(output.find("not writable"), std::string::npos) << output;
  EXPECT_NE(output.find("Read-only file system"), std::string::npos) << output;
}

TEST_F(ProcessFaultTest, TheTokenNeverReachesTheAccessLog) {
  const fs::path data = dir_ / "data";
  ServerProcess server(data, log(1), 0, /*no_auth=*/false);
  std::string token = readFile(data / "token");
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  ASSERT_EQ(token.size(), 64u);
  auto client = server.client();
  const httplib::Headers auth = {{"Authorization", "Bearer " + token}};
  const auto uploaded = upload(*client, kYongPng, auth);
  ASSERT_TRUE(uploaded && uploaded->status == 201);
  const std::string id = bodyOf(uploaded)["id"];
  auto label = client->Put(("/api/characters/" + id + "/strokes/0/label").c_str(), auth,
                           R"({"type": "横"})", "application/json");
  ASSERT_TRUE(label && label->status == 200);
  auto stop = client->Post("/api/stop", auth, "{}", "application/json");
  ASSERT_TRUE(stop && stop->status == 200);
  // Refused: a token one character off, and a token pasted into a query string.
  auto wrong = client->Post("/api/stop", {{"Authorization", "Bearer " + token.substr(1) + "0"}},
                            "{}", "application/json");
  ASSERT_TRUE(wrong && wrong->status == 401);
  auto query = client->Post(("/api/stop?token=" + token).c_str(), "{}", "application/json");
  ASSERT_TRUE(query && query->status == 401);
  EXPECT_EQ(server.terminate(), 0);
  const std::string access_log = readFile(log(1));
  EXPECT_NE(access_log.find("POST /api/characters 201"), std::string::npos) << access_log;
  EXPECT_NE(access_log.find("POST /api/stop 401"), std::string::npos) << access_log;
  EXPECT_EQ(access_log.find(token), std::string::npos) << access_log;
  EXPECT_EQ(access_log.find(token.substr(1, 32)), std::string::npos) << access_log;
}

TEST_F(ProcessFaultTest, ListeningSocketHasABacklogOf128AndIsNotShared) {
  ServerProcess server(dir_ / "data", log(1), 0);
  // A second server on the same port fails to start rather than taking half the connections.
  const std::string address = "127.0.0.1:" + std::to_string(server.port());
  const int code = runServerToExit(
      {"--listen", address, "--data", (dir_ / "other").string(), "--no-auth"}, log(2));
  EXPECT_EQ(code, 1);
  EXPECT_NE(readFile(log(2)).find("cannot bind " + address), std::string::npos) << readFile(log(2));
  EXPECT_TRUE(server.running());

  // ss shows a listening socket's backlog as its Send-Q.
  std::FILE* ss = ::popen(
      ("ss -Hltn 'sport = :" + std::to_string(server.port()) + "' 2>/dev/null").c_str(), "r");
  std::string output;
  char buffer[512];
  while (ss && std::fgets(buffer, sizeof buffer, ss)) output += buffer;
  const int ss_status = ss ? ::pclose(ss) : -1;
  if (ss_status != 0 || output.empty()) GTEST_SKIP() << "no ss (iproute2) to read the backlog";
  std::istringstream fields(output);
  std::string state, recv_q, send_q;
  fields >> state >> recv_q >> send_q;
  EXPECT_EQ(state, "LISTEN") << output;
  EXPECT_EQ(send_q, "128") << output;
}

}  // namespace
}  // namespace shufa::server
