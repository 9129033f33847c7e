// A shufa-server (App) on a free loopback port in its own thread, with a real data directory
// and the built-in arm simulator, and the HTTP calls the server tests make.
#pragma once

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <thread>

#include "app.hpp"
#include "server/test_files.hpp"

#include <httplib.h>  // last: its <resolv.h> breaks Eigen (see server/app_impl.hpp)

namespace shufa::server::test_support {

namespace fs = std::filesystem;
using nlohmann::json;

/// A server on a free port in its own thread, with its data directory.
class RunningServer {
 public:
  explicit RunningServer(const fs::path& data_dir, double time_scale = 0,
                         const std::function<void(ServerOptions&)>& configure = {}) {
    ServerOptions options;
    options.port = 0;
    options.data_dir = data_dir;
    options.armsim_time_scale = time_scale;
    if (configure) configure(options);
    app_ = std::make_unique<App>(options);
    port_ = app_->bind();
    thread_ = std::thread([this] { app_->listen(); });
    client_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    client_->set_read_timeout(60, 0);
    headers_ = {{"Authorization", "Bearer " + app_->token()}};
  }
  ~RunningServer() {
    app_->stop();
    thread_.join();
  }
  httplib::Client& client() { return *client_; }
  int port() const { return port_; }
  const httplib::Headers& auth() const { return headers_; }
  json post(const std::string& path, const json& body, int expected) {
    auto result = client_->Post(path.c_str(), headers_, body.dump(), "application/json");
    EXPECT_TRUE(result) << path;
    if (!result) return {};
    EXPECT_EQ(result->status, expected) << path << ": " << result->body;
    return json::parse(result->body);
  }
  json put(const std::string& path, const json& body, int expected) {
    auto result = client_->Put(path.c_str(), headers_, body.dump(), "application/json");
    EXPECT_TRUE(result) << path;
    if (!result) return {};
    EXPECT_EQ(result->status, expected) << path << ": " << result->body;
    return json::parse(result->body);
  }
  json del(const std::string& path, int expected) {
    auto result = client_->Delete(path.c_str(), headers_);
    EXPECT_TRUE(result) << path;
    if (!result) return {};
    EXPECT_EQ(result->status, expected) << path << ": " << result->body;
    return json::parse(result->body);
  }
  json get(const std::string& path, int expected = 200) {
    auto result = client_->Get(path.c_str());
    EXPECT_TRUE(result) << path;
    if (!result) return {};
    EXPECT_EQ(result->status, expected) << path << ": " << result->body;
    return json::parse(result->body);
  }
  json upload(const std::string& bytes, int expected = 201) {
    httplib::MultipartFormDataItems items = {{"image", bytes, "yong.png", "image/png"}};
    auto result = client_->Post("/api/characters", headers_, items);
    EXPECT_TRUE(result);
    if (!result) return {};
    EXPECT_EQ(result->status, expected) << result->body;
    return json::parse(result->body);
  }
  json waitForJob(const std::string& id, const std::string& state, double seconds = 30) {
    json job;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      job = get("/api/jobs/" + id);
      if (job.value("state", "") == state) return job;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return job;
  }

 private:
  std::unique_ptr<App> app_;
  int port_ = 0;
  std::thread thread_;
  std::unique_ptr<httplib::Client> client_;
  httplib::Headers headers_;
};

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    data_dir_ = fs::temp_directory_path() /
                ("shufa-server-test-" + std::to_string(::getpid()) + "-" +
                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(data_dir_);
  }
  void TearDown() override { fs::remove_all(data_dir_); }
  fs::path data_dir_;
};

}  // namespace shufa::server::test_support
