// What a careless or hostile client, or a controller talking garbage, must not do to the
// server: crash it, wedge it, or get joint values past an arm's limits.
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/running_server.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;
using test_support::kYongPng;
using test_support::readFile;
using test_support::RunningServer;
using test_support::ServerTest;

/// A "controller" on a free loopback port that answers everything with bytes that are not
/// text (a serial line at the wrong baud rate).
class GarbageController {
 public:
  GarbageController() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address);
    ::listen(fd_, 4);
    socklen_t length = sizeof address;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
    thread_ = std::thread([this] {
      while (!stop_) {
        const int client = ::accept(fd_, nullptr, nullptr);
        if (client < 0) return;
        for (int i = 0; i < 50 && !stop_; ++i) {
          const char noise[] = "\xff\xfe\x80 wrong baud\r\n";
          if (::send(client, noise, sizeof noise - 1, MSG_NOSIGNAL) < 0) break;
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        ::close(client);
      }
    });
  }
  ~GarbageController() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    thread_.join();
  }
  int port() const { return port_; }

 private:
  int fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST_F(ServerTest, AControllerTalkingGarbageFailsTheJobAndNothingElse) {
  GarbageController garbage;
  RunningServer server(data_dir_);
  server.put("/api/controller", {{"url", "tcp://127.0.0.1:" + std::to_string(garbage.port())}},
             200);
  const json test = server.post("/api/controller/test", json::object(), 200);
  EXPECT_EQ(test["ok"], false);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = server.post("/api/jobs", {{"character", character}}, 201)["id"];
  server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  const json failed = server.waitForJob(job, "failed", 30);
  ASSERT_EQ(failed["state"], "failed") << failed;
  EXPECT_EQ(failed["last_acked_line"], -1);  // nothing was acknowledged
  // The job list and the job's events still answer, as JSON.
  EXPECT_EQ(server.get("/api/jobs")["jobs"].size(), 1u);
  auto events = server.client().Get(("/api/jobs/" + job + "/events").c_str());
  ASSERT_TRUE(events);
  EXPECT_NE(events->body.find("\"state\":\"failed\""), std::string::npos);
  EXPECT_EQ(server.get("/api/health")["ok"], true);
}

TEST_F(ServerTest, DeeplyNestedJsonIsRefusedNotACrash) {
  RunningServer server(data_dir_);
  const std::string deep =
      "{\"name\": \"deep\", \"pad\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  for (const std::string route : {"/api/arms", "/api/jobs", "/api/models"}) {
    auto result = server.client().Post(route.c_str(), server.auth(), deep, "application/json");
    ASSERT_TRUE(result) << route;
    EXPECT_EQ(result->status, 400) << route << ": " << result->body.substr(0, 200);
  }
  httplib::MultipartFormDataItems items = {{"file", deep, "deep.json", "application/json"}};
  auto result = server.client().Post("/api/datasets", server.auth(), items);
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 400);
  // Numbers beyond a double are bad input too.
  result = server.client().Post("/api/jobs", server.auth(), "{\"character\": 1e400}",
                                "application/json");
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 400);
  EXPECT_EQ(server.get("/api/health")["ok"], true);
}

TEST_F(ServerTest, AJobIsNotDispatchedWhenItsArmFileChangedSincePlanning) {
  RunningServer server(data_dir_);
  json arm = json::parse(readFile(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json"));
  arm["name"] = "my-arm";
  server.post("/api/arms", arm, 201);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job =
      server.post("/api/jobs", {{"character", character}, {"arm", "my-arm"}}, 201)["id"];
  // Now joint 1 may not pass 5 degrees: the planned job's base turns further than that.
  arm["joints"][0]["min_deg"] = -5;
  arm["joints"][0]["max_deg"] = 5;
  server.post("/api/arms", arm, 201);
  const json refused = server.post("/api/jobs/" + job + "/dispatch", json::object(), 409);
  EXPECT_NE(refused["error"].get<std::string>().find("changed"), std::string::npos) << refused;
  EXPECT_EQ(server.get("/api/jobs/" + job)["state"], "planned");
  // More joints than G-code carries are refused when the arm is given.
  json seven = arm;
  seven["name"] = "seven";
  seven["joints"][0]["min_deg"] = -120;
  seven["joints"][0]["max_deg"] = 120;
  while (seven["joints"].size() < 7) seven["joints"].push_back(seven["joints"][3]);
  seven["home_deg"] = {0, -60, 90, -30, -30, -30, -30};
  const json too_many = server.post("/api/arms", seven, 400);
  EXPECT_NE(too_many["error"].get<std::string>().find("at most 6"), std::string::npos) << too_many;
}

TEST_F(ServerTest, OpenStreamsAreBoundedAndStopStillAnswers) {
  RunningServer server(data_dir_);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = server.post("/api/jobs", {{"character", character}}, 201)["id"];
  // Event streams of a planned job stay open; open as many as the server allows.
  std::atomic<bool> hang_up{false};
  std::atomic<int> open{0};
  std::vector<std::thread> clients;
  for (int i = 0; i < 16; ++i) {
    clients.emplace_back([&] {
      httplib::Client client("127.0.0.1", server.port());
      client.Get(("/api/jobs/" + job + "/events").c_str(), [&](const char*, size_t) {
        static thread_local bool counted = false;
        if (!counted) {
          counted = true;
          ++open;
        }
        return !hang_up;
      });
    });
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (open < 16 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(open, 16);
  auto one_more = server.client().Get(("/api/jobs/" + job + "/events").c_str());
  ASSERT_TRUE(one_more);
  EXPECT_EQ(one_more->status, 503);
  EXPECT_TRUE(json::parse(one_more->body).contains("error"));
  // Short requests still find a worker: STOP above all.
  const auto before = std::chrono::steady_clock::now();
  server.post("/api/stop", json::object(), 200);
  EXPECT_LT(std::chrono::steady_clock::now() - before, std::chrono::seconds(5));
  hang_up = true;
  for (auto& client : clients) client.join();
}

/// A fresh TCP connection to the loopback port whose reads wait up to 10 s (longer than the
/// server's own read timeout, 5 s); -1 when it cannot be made.
int connectLoopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = htons(static_cast<uint16_t>(port));
  timeval wait{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// One request written as given over a fresh TCP connection; the status line's code, and
/// the body.
std::pair<int, std::string> rawExchange(int port, const std::string& request) {
  const int fd = connectLoopback(port);
  if (fd < 0) return {-1, ""};
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string answer;
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    answer.append(buffer, static_cast<size_t>(n));
    const size_t head_end = answer.find("\r\n\r\n");
    const size_t length_at = answer.find("Content-Length: ");
    if (head_end != std::string::npos && length_at != std::string::npos &&
        answer.size() >= head_end + 4 + std::stoul(answer.substr(length_at + 16)))
      break;
  }
  ::close(fd);
  if (answer.rfind("HTTP/1.1 ", 0) != 0) return {-1, answer};
  const size_t head_end = answer.find("\r\n\r\n");
  return {std::stoi(answer.substr(9, 3)),
          head_end == std::string::npos ? "" : answer.substr(head_end + 4)};
}

// curl -X POST sends neither Content-Length nor Transfer-Encoding: an empty body (RFC 9112
// section 6.3), answered at once, not a 400 after the read timeout.
TEST_F(ServerTest, APostWithoutContentLengthHasAnEmptyBody) {
  RunningServer server(data_dir_);
  const std::string auth = server.auth().begin()->second;
  for (const std::string path : {"/api/stop", "/api/controller/test", "/api/controller/unlock"}) {
    const auto [status, body] = rawExchange(
        server.port(), "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: " + auth +
                           "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status, 200) << path << ": " << body;
    EXPECT_FALSE(json::parse(body, nullptr, false).is_discarded()) << path << ": " << body;
  }
  // And a job's dispatch the same way.
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = server.post("/api/jobs", {{"character", character}}, 201)["id"];
  const auto [status, body] = rawExchange(
      server.port(), "POST /api/jobs/" + job + "/dispatch HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
                         "Authorization: " + auth + "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status, 202) << body;
  EXPECT_EQ(server.waitForJob(job, "done")["state"], "done");
}

// `curl --data-binary @photo.png` labels the bytes form-encoded, which httplib caps at 8 KiB:
// the upload is sniffed from its bytes whatever the label.
TEST_F(ServerTest, ARawUploadOver8KiBIsStoredWhateverItsContentType) {
  RunningServer server(data_dir_);
  const cv::Mat small = cv::imdecode(std::vector<unsigned char>(kYongPng.begin(), kYongPng.end()),
                                     cv::IMREAD_GRAYSCALE);
  cv::Mat large;
  cv::resize(small, large, {}, 4, 4, cv::INTER_CUBIC);
  std::vector<unsigned char> png;
  cv::imencode(".png", large, png);
  ASSERT_GT(png.size(), 8192u);
  auto result =
      server.client().Post("/api/characters", server.auth(), std::string(png.begin(), png.end()),
                           "application/x-www-form-urlencoded");
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 201) << result->body;
  EXPECT_EQ(json::parse(result->body)["strokes"].size(), 5u);
}

// Only literal loopback addresses and the name localhost count as loopback.
TEST(ServerHosts, LoopbackIsALiteralAddressOrLocalhost) {
  for (const char* yes : {"127.0.0.1", "127.1.2.3", "localhost", "::1"})
    EXPECT_TRUE(isLoopback(yes)) << yes;
  for (const char* no : {"127.evil.example", "127.studio.example", "127.0.0.1.nip.io", "0.0.0.0",
                         "10.0.0.1", "evil.example", "", "128.0.0.1"})
    EXPECT_FALSE(isLoopback(no)) << no;
  EXPECT_EQ(hostName("[::1]:8080"), "::1");
  EXPECT_EQ(hostName("LocalHost:8080"), "localhost");
  EXPECT_EQ(hostName("studio.example"), "studio.example");
}

// A DNS-rebinding page reaches the server under its own name: every route refuses it, in
// both modes, and --no-auth no longer takes 127.-prefixed names for loopback.
TEST_F(ServerTest, RequestsNamingAnotherHostAreRefused) {
  RunningServer server(data_dir_, 0, [](ServerOptions& options) {
    options.no_auth = true;
    options.public_hosts = {"studio.example"};
  });
  const std::string port = std::to_string(server.port());
  const auto get = [&](const std::string& host, const std::string& path) {
    return rawExchange(server.port(), "GET " + path + " HTTP/1.1\r\nHost: " + host +
                                          "\r\nConnection: close\r\n\r\n");
  };
  for (const std::string path : {"/api/characters", "/api/datasets/teacher", "/api/controller"}) {
    EXPECT_EQ(get("evil.example:" + port, path).first, 421) << path;
    EXPECT_EQ(get("127.evil.example:" + port, path).first, 421) << path;
    EXPECT_EQ(get("127.0.0.1:" + port, path).first, 200) << path;
  }
  EXPECT_EQ(get("localhost:" + port, "/api/health").first, 200);
  EXPECT_EQ(get("STUDIO.example", "/api/health").first, 200);  // names are case-insensitive
  EXPECT_EQ(get("", "/api/health").first, 421);
  const auto [status, body] =
      rawExchange(server.port(), "POST /api/stop HTTP/1.1\r\nHost: 127.evil.example:" + port +
                                     "\r\nOrigin: http://127.evil.example:" + port +
                                     "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status, 421) << body;
  EXPECT_NE(json::parse(body)["error"].get<std::string>().find("--public-host"), std::string::npos);
}

TEST(ServerHosts, NoAuthRefusesANameThatOnlyLooksLikeLoopback) {
  const std::string command = std::string(SHUFA_SERVER_BINARY) +
                              " --no-auth --listen 127.studio.example:0 --data /nonexistent 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[512];
  while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
  const int status = ::pclose(pipe);
  EXPECT_EQ(WEXITSTATUS(status), 2) << output;
  EXPECT_NE(output.find("loopback"), std::string::npos) << output;
}

// 64 kept-alive clients polling and 16 open event streams held every worker of a fixed pool:
// STOP waited until the crowd quit. Now each connection has a thread: STOP and health are
// answered while the crowd goes on (within the client's 10 s; they used to need the crowd
// to stop, which here it does only after 15 s).
TEST_F(ServerTest, StopAnswersWhileACrowdOfKeptAliveClientsPolls) {
  RunningServer server(data_dir_);
  const std::string character = server.upload(kYongPng)["id"];
  const std::string job = server.post("/api/jobs", {{"character", character}}, 201)["id"];
  std::atomic<bool> done{false};
  std::atomic<int> polled{0};
  std::vector<std::thread> crowd;
  for (int i = 0; i < 64; ++i) {
    crowd.emplace_back([&] {
      httplib::Client client("127.0.0.1", server.port());
      client.set_keep_alive(true);
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
      while (!done && std::chrono::steady_clock::now() < until) {
        if (client.Get("/api/health")) ++polled;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
  }
  for (int i = 0; i < 16; ++i) {
    crowd.emplace_back([&] {
      httplib::Client client("127.0.0.1", server.port());
      client.set_read_timeout(20, 0);
      // A planned job's events stay open (a heartbeat every 5 s) until the receiver stops.
      client.Get(("/api/jobs/" + job + "/events").c_str(),
                 [&](const char*, size_t) { return !done.load(); });
    });
  }
  while (polled < 64 * 4) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  httplib::Client stopper("127.0.0.1", server.port());
  stopper.set_connection_timeout(10, 0);
  stopper.set_read_timeout(10, 0);
  const auto stop = stopper.Post("/api/stop", server.auth(), "{}", "application/json");
  const auto health = stopper.Get("/api/health");
  const bool crowd_still_polling = !done && polled > 0;
  done = true;
  for (auto& thread : crowd) thread.join();
  ASSERT_TRUE(stop) << httplib::to_string(stop.error());
  EXPECT_EQ(stop->status, 200);
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_TRUE(crowd_still_polling);
}

// Loose values are refused naming the field, not taken for something else.
TEST_F(ServerTest, LooseValuesAreRefusedNamingTheField) {
  RunningServer server(data_dir_);
  const std::string character = server.upload(kYongPng)["id"];
  const json column =
      server.post("/api/jobs", {{"character", character}, {"layout", {{"column", "yes"}}}}, 400);
  EXPECT_NE(column["error"].get<std::string>().find("layout.column"), std::string::npos);
  json arm = json::parse(readFile(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json"));
  arm["name"] = "huge";
  arm["joints"][0]["min_deg"] = -1e308;
  arm["joints"][0]["max_deg"] = 1e308;
  const json huge = server.post("/api/arms", arm, 400);
  EXPECT_NE(huge["error"].get<std::string>().find("min_deg"), std::string::npos) << huge;
  EXPECT_EQ(huge["error"].get<std::string>().find(data_dir_.string()), std::string::npos);
  server.get("/api/arms/huge", 404);
}

TEST_F(ServerTest, NoNulInPathsAndNoGestureThatDoesNotMove) {
  RunningServer server(data_dir_);
  const auto js = server.client().Get("/index.html%00.js");
  ASSERT_TRUE(js);
  EXPECT_EQ(js->status, 400);
  EXPECT_EQ(js->get_header_value("Content-Type").find("javascript"), std::string::npos);
  const std::string still = R"({"units": "mm", "points": [{"t": 0, "x": 5, "y": 5},
      {"t": 0.1, "x": 5, "y": 5}, {"t": 0.2, "x": 5, "y": 5}]})";
  httplib::MultipartFormDataItems items = {{"file", still, "still.json", "application/json"},
                                           {"style", "mine", "", ""},
                                           {"type", "横", "", ""}};
  auto refused = server.client().Post("/api/gestures", server.auth(), items);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 400) << refused->body;
  EXPECT_NE(refused->body.find("does not move"), std::string::npos) << refused->body;
  // A file the readers refuse is named as the client sent it, not by the server's copy.
  items[0] = {"file", "{not json", "broken.json", "application/json"};
  auto broken = server.client().Post("/api/gestures", server.auth(), items);
  ASSERT_TRUE(broken);
  EXPECT_EQ(broken->status, 400) << broken->body;
  EXPECT_NE(broken->body.find("broken.json"), std::string::npos) << broken->body;
  EXPECT_EQ(broken->body.find(data_dir_.string()), std::string::npos) << broken->body;
  EXPECT_TRUE(server.get("/api/gestures?style=mine")["gestures"].empty());
}

// A 28 KB 7000 x 7000 one-bit PNG of a plus took 62.9 s and 787 MB. It is cleaned at the
// scale its strokes need and mapped back; what would still run long is refused with 422
// once the budget is spent, and nothing is stored.
TEST_F(ServerTest, ALargeCheapImageIsBoundedWork) {
  cv::Mat plus(7000, 7000, CV_8U, cv::Scalar(255));
  plus(cv::Rect(1000, 3300, 5000, 400)).setTo(0);
  plus(cv::Rect(3300, 1000, 400, 5000)).setTo(0);
  std::vector<unsigned char> png;
  cv::imencode(".png", plus, png, {cv::IMWRITE_PNG_BILEVEL, 1});
  ASSERT_LT(png.size(), 100'000u);
  const std::string bytes(png.begin(), png.end());
  {
    // A generous budget: a sanitizer build is several times slower.
    RunningServer server(data_dir_, 0, [](ServerOptions& o) { o.decompose_budget_s = 60; });
    const json character = server.upload(bytes);
    ASSERT_EQ(character["strokes"].size(), 2u) << character.dump().substr(0, 300);
    const json box = character["characters"][0]["box"];
    ASSERT_EQ(box.size(), 4u);
    EXPECT_NEAR(box[0].get<double>(), 1000, 20);
    EXPECT_NEAR(box[1].get<double>(), 1000, 20);
    EXPECT_NEAR(box[2].get<double>(), 5000, 40);
    EXPECT_NEAR(box[3].get<double>(), 5000, 40);
  }
  std::filesystem::remove_all(data_dir_);
  RunningServer server(data_dir_, 0, [](ServerOptions& o) { o.decompose_budget_s = 1e-4; });
  const json refused = server.upload(bytes, 422);
  EXPECT_NE(refused.value("error", "").find("ran out of time"), std::string::npos) << refused;
  EXPECT_TRUE(server.get("/api/characters")["characters"].empty());
}

json datasetOf(const std::vector<std::pair<std::string, double>>& strokes) {
  json list = json::array();
  for (const auto& [type, value] : strokes)
    list.push_back(
        {{"type", type}, {"character", "x"}, {"features", std::vector<double>(28, value)}});
  return {{"strokes", list}};
}

// Features of 1e300 trained a model to "done" that activation then refused; its error named
// the model file's absolute path. Such a data set is refused, a model that does not load
// back never reaches "done", and errors name the model, not the server's files.
TEST_F(ServerTest, DataSetsAreValidatedAndModelErrorsNameNoPath) {
  RunningServer server(data_dir_);
  auto import = [&](const std::string& content, const std::string& file_name,
                    const std::string& classes) {
    httplib::MultipartFormDataItems items = {{"file", content, file_name, "text/plain"}};
    if (!classes.empty()) items.push_back({"classes", classes, "", ""});
    return server.client().Post("/api/datasets", server.auth(), items);
  };
  const auto huge = import(datasetOf({{"横", 1e300}, {"竖", -1e300}}).dump(), "huge.json", "");
  ASSERT_TRUE(huge);
  EXPECT_EQ(huge->status, 400) << huge->body;
  EXPECT_NE(huge->body.find("feature"), std::string::npos) << huge->body;
  const auto huge_libsvm = import("1 1:1e300\n2 1:-1e300\n", "huge.libsvm", R"(["横", "竖"])");
  ASSERT_TRUE(huge_libsvm);
  EXPECT_EQ(huge_libsvm->status, 400) << huge_libsvm->body;
  EXPECT_TRUE(server.get("/api/datasets")["datasets"].size() <= 1u);  // the teacher's own

  const auto fine = import(
      datasetOf(
          {{"横", 0.1}, {"横", 0.12}, {"横", 0.14}, {"竖", -0.1}, {"竖", -0.12}, {"竖", -0.14}})
          .dump(),
      "fine.json", "");
  ASSERT_TRUE(fine);
  ASSERT_EQ(fine->status, 201) << fine->body;
  const std::string dataset = json::parse(fine->body)["id"];
  const std::string model = server.post(
      "/api/models", {{"base", "none"}, {"folds", 0}, {"datasets", {dataset}}}, 202)["id"];
  json state = json::object();
  for (int i = 0;
       i < 600 && state.value("state", "") != "done" && state.value("state", "") != "failed"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    state = server.get("/api/models/" + model);
  }
  ASSERT_EQ(state["state"], "done") << state;
  // The file damaged after training: activation is refused naming the model only.
  std::FILE* file = std::fopen((data_dir_ / "models" / (model + ".model")).c_str(), "w");
  ASSERT_NE(file, nullptr);
  std::fputs("not a model\n", file);
  std::fclose(file);
  const json refused = server.post("/api/models/" + model + "/activate", json::object(), 409);
  const std::string message = refused.value("error", "");
  EXPECT_NE(message.find(model), std::string::npos) << message;
  EXPECT_EQ(message.find(data_dir_.string()), std::string::npos) << message;
  EXPECT_EQ(message.find("/models/"), std::string::npos) << message;
  EXPECT_EQ(server.get("/api/models")["active"], "default");
}

/// Sends the request and reads every byte the server sends until it closes the connection
/// (or 10 s pass). Returns what came, and whether the server closed.
std::pair<std::string, bool> rawConversation(int port, const std::string& request) {
  const int fd = connectLoopback(port);
  if (fd < 0) return {"", false};
  for (size_t sent = 0; sent < request.size();) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may close while a refused body is still being sent
    sent += static_cast<size_t>(n);
  }
  std::string answer;
  char buffer[4096];
  ssize_t n = 0;
  while ((n = ::recv(fd, buffer, sizeof buffer, 0)) > 0)
    answer.append(buffer, static_cast<size_t>(n));
  ::close(fd);
  return {answer, n == 0 || (n < 0 && errno == ECONNRESET)};
}

size_t countAnswers(const std::string& conversation) {
  size_t count = 0;
  for (size_t at = conversation.find("HTTP/1.1 "); at != std::string::npos;
       at = conversation.find("HTTP/1.1 ", at + 1))
    ++count;
  return count;
}

// A body refused unread (no token, or a Host not served) was read as requests: nine bogus
// ones after a multipart upload. A body that is itself a request must not be answered.
TEST_F(ServerTest, ABodyRefusedUnreadIsNeverReadAsARequest) {
  RunningServer server(data_dir_);
  // Longer than httplib's 4 KiB read buffer, which hid a short body.
  std::string smuggled;
  for (int i = 0; i < 2000; ++i) smuggled += "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  const std::string length = std::to_string(smuggled.size());
  for (const auto& [head, status] :
       {std::pair<std::string, int>{"POST /api/characters HTTP/1.1\r\nHost: 127.0.0.1\r\n", 401},
        {"POST /api/stop HTTP/1.1\r\nHost: rebound.example\r\n", 421}}) {
    const auto [conversation, closed] = rawConversation(
        server.port(),
        head + "Content-Type: image/png\r\nContent-Length: " + length + "\r\n\r\n" + smuggled);
    EXPECT_EQ(conversation.rfind("HTTP/1.1 " + std::to_string(status), 0), 0u) << conversation;
    EXPECT_EQ(countAnswers(conversation), 1u) << conversation;
    EXPECT_EQ(conversation.find("\"ok\":true"), std::string::npos) << conversation;
    EXPECT_TRUE(closed) << "the connection was kept open after a refused body";
  }
}

std::string chunked(const std::string& bytes, size_t chunk_bytes) {
  std::string body;
  for (size_t at = 0; at < bytes.size(); at += chunk_bytes) {
    const std::string chunk = bytes.substr(at, chunk_bytes);
    char size[32];
    std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
    body += size + chunk + "\r\n";
  }
  return body + "0\r\n\r\n";
}

// A chunked body was read whole past the 20 MiB limit (1 GB seen) and stored (a 100 MB
// PNG). Chunked bodies count against the same limit: within it they are taken, past it the
// reading stops with 413 and nothing of it is kept.
TEST_F(ServerTest, ChunkedBodiesCountAgainstTheLimit) {
  RunningServer server(data_dir_);
  const std::string auth = server.auth().begin()->second;
  const std::string head =
      "POST /api/characters HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: " + auth +
      "\r\nContent-Type: image/png\r\n";
  const auto [small_status, small_answer] =
      rawExchange(server.port(), head + "Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n" +
                                     chunked(std::string(kYongPng), 4096));
  EXPECT_EQ(small_status, 201) << small_answer;
  ASSERT_EQ(server.get("/api/characters")["characters"].size(), 1u);

  const std::string big(24u << 20, 'x');
  const auto [conversation, closed] =
      rawConversation(server.port(), head + "Transfer-Encoding: chunked\r\n\r\n" +
                                         chunked("\x89PNG\r\n\x1a\n" + big, 1 << 20));
  EXPECT_EQ(conversation.rfind("HTTP/1.1 413", 0), 0u) << conversation.substr(0, 300);
  EXPECT_EQ(countAnswers(conversation), 1u) << conversation.substr(0, 300);
  EXPECT_TRUE(closed);
  // Declared too large: refused before a byte of it is read.
  const auto [declared, declared_closed] =
      rawConversation(server.port(), head + "Content-Length: 1000000000\r\n\r\n\x89PNG\r\n\x1a\n");
  EXPECT_EQ(declared.rfind("HTTP/1.1 413", 0), 0u) << declared;
  EXPECT_TRUE(declared_closed);
  EXPECT_EQ(server.get("/api/characters")["characters"].size(), 1u);
  // A body sent to no route counts the same; one on a method that takes none (httplib
  // would not read it) is refused; neither is read as requests.
  for (const auto& [line, status] :
       {std::pair<std::string, std::string>{"POST /api/no-such-route", "413"},
        {"DELETE /api/datasets/0123456789abcdef", "400"},
        {"GET /api/health", "400"}}) {
    SCOPED_TRACE(line);
    const auto [answer, answer_closed] = rawConversation(
        server.port(), line + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: " + auth +
                           "\r\nTransfer-Encoding: chunked\r\n\r\n" + chunked(big, 1 << 20));
    EXPECT_EQ(answer.rfind("HTTP/1.1 " + status, 0), 0u) << answer.substr(0, 300);
    EXPECT_EQ(countAnswers(answer), 1u) << answer.substr(0, 600);
    EXPECT_TRUE(answer_closed);
  }
}

}  // namespace
}  // namespace shufa::server
