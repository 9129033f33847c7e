// shufa-server over real HTTP on loopback: a real SQLite data directory in a temp folder and
// the built-in arm simulator as the controller.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server/running_server.hpp"

namespace shufa::server {
namespace {

using test_support::kYongPng;
using test_support::readFile;
using test_support::RunningServer;
using test_support::ServerTest;

namespace fs = std::filesystem;
using nlohmann::json;

TEST_F(ServerTest, HealthAndErrorsAreJson) {
  RunningServer server(data_dir_);
  const json health = server.get("/api/health");
  EXPECT_EQ(health["ok"], true);
  EXPECT_TRUE(health["version"].is_string());
  EXPECT_TRUE(server.get("/api/nope", 404).contains("error"));
  EXPECT_TRUE(server.get("/api/characters/0123456789abcdef", 404).contains("error"));
  EXPECT_TRUE(server.get("/api/jobs/0123456789abcdef", 404).contains("error"));
  // Path traversal never reaches outside the static folder.
  auto traversal = server.client().Get("/../CMakeLists.txt");
  ASSERT_TRUE(traversal);
  EXPECT_GE(traversal->status, 400);
  EXPECT_EQ(traversal->body.find("cmake_minimum_required"), std::string::npos);
}

TEST_F(ServerTest, MutatingRoutesNeedTheToken) {
  RunningServer server(data_dir_);
  auto result = server.client().Post("/api/characters", kYongPng, "image/png");
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 401);
  EXPECT_TRUE(json::parse(result->body).contains("error"));
  httplib::Headers wrong = {{"Authorization", "Bearer not-the-token"}};
  result = server.client().Post("/api/stop", wrong, "", "application/json");
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 401);
  EXPECT_EQ(fs::status(data_dir_ / "token").permissions() & fs::perms::others_read,
            fs::perms::none);
}

TEST_F(ServerTest, UploadDecomposesAndServesEveryFile) {
  RunningServer server(data_dir_);
  const json character = server.upload(kYongPng);
  ASSERT_TRUE(character["id"].is_string());
  const std::string id = character["id"];
  ASSERT_EQ(character["strokes"].size(), 5u);  // 永: 点 横折钩 横撇 撇 捺 (golden test)
  // The PNG header's own width (IHDR, bytes 16-19, big-endian).
  const int png_width =
      (static_cast<unsigned char>(kYongPng[18]) << 8) | static_cast<unsigned char>(kYongPng[19]);
  EXPECT_EQ(character["input"]["width"], png_width);
  for (const auto& stroke : character["strokes"]) {
    EXPECT_TRUE(stroke["type"].is_string());
    auto mask = server.client().Get(stroke["mask"].get<std::string>().c_str());
    ASSERT_TRUE(mask);
    EXPECT_EQ(mask->status, 200);
    EXPECT_EQ(mask->body.substr(1, 3), "PNG");
  }
  auto image = server.client().Get(character["image"].get<std::string>().c_str());
  ASSERT_TRUE(image);
  EXPECT_EQ(image->body, kYongPng);
  auto overlay = server.client().Get(character["overlay"].get<std::string>().c_str());
  ASSERT_TRUE(overlay);
  EXPECT_EQ(overlay->status, 200);
  // The raw body works as well; both are listed, newest first, and read back whole.
  auto raw = server.client().Post("/api/characters", server.auth(), kYongPng, "image/png");
  ASSERT_TRUE(raw);
  EXPECT_EQ(raw->status, 201);
  const json list = server.get("/api/characters");
  ASSERT_EQ(list["characters"].size(), 2u);
  EXPECT_EQ(list["characters"][1]["id"], id);
  // The upload answers what reading the character back answers, to the byte (the upload
  // builds its answer from the document it stored, not from the database).
  const json again = server.get("/api/characters/" + id);
  EXPECT_EQ(again.dump(), character.dump());
  EXPECT_TRUE(again["stages"]["contours"].is_array());
}

// The paper's method runs beside the default when asked (?method= or a form field), says so,
// and splits 永 otherwise than the bridge method (into fewer strokes: it cannot cut the
// joins); an unknown method is refused and stores nothing.
TEST_F(ServerTest, UploadsChooseThePapersMethod) {
  RunningServer server(data_dir_);
  const json bridges = server.upload(kYongPng);
  EXPECT_EQ(bridges["method"], "bridges");
  auto by_query =
      server.client().Post("/api/characters?method=paper", server.auth(), kYongPng, "image/png");
  ASSERT_TRUE(by_query);
  ASSERT_EQ(by_query->status, 201) << by_query->body;
  const json paper = json::parse(by_query->body);
  EXPECT_EQ(paper["method"], "paper");
  EXPECT_LT(paper["strokes"].size(), bridges["strokes"].size());
  httplib::MultipartFormDataItems items = {{"image", kYongPng, "yong.png", "image/png"},
                                           {"method", "paper", "", ""}};
  auto by_field = server.client().Post("/api/characters", server.auth(), items);
  ASSERT_TRUE(by_field);
  ASSERT_EQ(by_field->status, 201) << by_field->body;
  EXPECT_EQ(json::parse(by_field->body)["strokes"].size(), paper["strokes"].size());
  auto unknown =
      server.client().Post("/api/characters?method=magic", server.auth(), kYongPng, "image/png");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 400);
  EXPECT_TRUE(json::parse(unknown->body)["error"].is_string());
  EXPECT_EQ(server.get("/api/characters")["characters"].size(), 3u);
}

TEST_F(ServerTest, BadUploadsAreRefusedClearly) {
  RunningServer server(data_dir_);
  EXPECT_EQ(server.upload("not an image at all", 400)["error"].is_string(), true);
  auto empty = server.client().Post("/api/characters", server.auth(), "", "image/png");
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->status, 400);
  const std::string truncated = kYongPng.substr(0, kYongPng.size() / 2);
  auto cut = server.client().Post("/api/characters", server.auth(), truncated, "image/png");
  ASSERT_TRUE(cut);
  EXPECT_GE(cut->status, 400);
  EXPECT_LT(cut->status, 500);
  const std::string huge(21 << 20, 'x');
  auto large = server.client().Post("/api/characters", server.auth(), huge, "image/png");
  if (large) {
    EXPECT_EQ(large->status, 413);  // or the connection is closed: both refuse it
  }
  EXPECT_TRUE(server.get("/api/characters")["characters"].empty());
  EXPECT_EQ(server.get("/api/health")["ok"], true);  // still serving
}

TEST_F(ServerTest, JobIsPlannedDispatchedAndDone) {
  RunningServer server(data_dir_);
  const std::string id = server.upload(kYongPng)["id"];
  EXPECT_TRUE(server.post("/api/jobs", json::parse("{\"character\": 3}"), 400).contains("error"));
  auto malformed = server.client().Post("/api/jobs", server.auth(), "{", "application/json");
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
  server.post("/api/jobs", {{"character", "0123456789abcdef"}}, 404);
  server.post("/api/jobs", {{"character", id}, {"style", "no-such-style"}}, 404);
  server.post("/api/jobs", {{"character", id}, {"style", "../../etc/passwd"}}, 400);

  const json job = server.post("/api/jobs", {{"character", id}}, 201);
  ASSERT_EQ(job["state"], "planned");
  ASSERT_EQ(job["preflight"]["ok"], true) << job["preflight"];
  EXPECT_GT(job["lines"].get<int>(), 100);
  EXPECT_EQ(job["board"]["strokes"].size(), 5u);
  ASSERT_EQ(job["board"]["cells"].size(), 1u);
  EXPECT_EQ(job["board"]["cells"][0], json::parse("[0.0, 0.0, 80.0]"));
  const json arms = server.get("/api/arms");
  ASSERT_EQ(arms["arms"].size(), 1u);
  EXPECT_GT(arms["arms"][0]["pen"]["lift_mm"].get<double>(), 0);
  EXPECT_FALSE(job.contains("gcode"));
  const std::string job_id = job["id"];
  const json running = server.post("/api/jobs/" + job_id + "/dispatch", json::object(), 202);
  EXPECT_EQ(running["state"], "running");
  const json done = server.waitForJob(job_id, "done");
  ASSERT_EQ(done["state"], "done") << done;
  EXPECT_DOUBLE_EQ(done["progress"].get<double>(), 1.0);
  EXPECT_EQ(done["last_acked_line"].get<long>() + 1, job["lines"].get<long>());
  server.post("/api/jobs/" + job_id + "/dispatch", json::object(), 409);  // not planned
}

TEST_F(ServerTest, JobEventsStreamUntilTheJobEnds) {
  RunningServer server(data_dir_, 0.05);
  const std::string id = server.upload(kYongPng)["id"];
  const std::string job_id = server.post("/api/jobs", {{"character", id}}, 201)["id"];
  server.post("/api/jobs/" + job_id + "/dispatch", json::object(), 202);
  std::string stream;
  httplib::Client events("127.0.0.1", server.port());
  events.set_read_timeout(60, 0);
  auto result =
      events.Get(("/api/jobs/" + job_id + "/events").c_str(), [&](const char* data, size_t length) {
        stream.append(data, length);
        return true;
      });
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 200);
  EXPECT_EQ(result->get_header_value("Content-Type"), "text/event-stream");
  std::vector<json> jobs;
  for (size_t at = stream.find("data: "); at != std::string::npos;
       at = stream.find("data: ", at + 1)) {
    jobs.push_back(json::parse(stream.substr(at + 6, stream.find('\n', at) - at - 6)));
  }
  ASSERT_GE(jobs.size(), 2u) << stream;
  EXPECT_EQ(jobs.back()["state"], "done");
  for (size_t i = 1; i < jobs.size(); ++i) {
    EXPECT_GE(jobs[i]["progress"].get<double>(), jobs[i - 1]["progress"].get<double>());
  }
  EXPECT_EQ(server.client().Get("/api/jobs/0123456789abcdef/events")->status, 404);
}

TEST_F(ServerTest, PreflightFailureCannotBeDispatched) {
  RunningServer server(data_dir_);
  const std::string id = server.upload(kYongPng)["id"];
  const json job =
      server.post("/api/jobs", {{"character", id}, {"layout", {{"cell_mm", 1000}}}}, 201);
  EXPECT_EQ(job["preflight"]["ok"], false);
  EXPECT_TRUE(job["preflight"]["board_mm"].is_array());
  const json refused =
      server.post("/api/jobs/" + job["id"].get<std::string>() + "/dispatch", json::object(), 409);
  EXPECT_NE(refused["error"].get<std::string>().find("preflight"), std::string::npos);
}

TEST_F(ServerTest, StopCancelsARunningJob) {
  RunningServer server(data_dir_, 1);  // real time: the job runs for seconds
  const std::string id = server.upload(kYongPng)["id"];
  const std::string job_id = server.post("/api/jobs", {{"character", id}}, 201)["id"];
  server.post("/api/jobs/" + job_id + "/dispatch", json::object(), 202);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const json other = server.post("/api/jobs", {{"character", id}}, 201);
  server.post("/api/jobs/" + other["id"].get<std::string>() + "/dispatch", json::object(), 409);
  EXPECT_EQ(server.post("/api/stop", json::object(), 200)["stopped"], 1);
  const json stopped = server.waitForJob(job_id, "cancelled", 10);
  EXPECT_EQ(stopped["state"], "cancelled") << stopped;
  EXPECT_LT(stopped["progress"].get<double>(), 1.0);
}

TEST_F(ServerTest, TeacherLabelsAndEverythingElseSurviveARestart) {
  std::string id, job_id;
  {
    RunningServer server(data_dir_);
    id = server.upload(kYongPng)["id"];
    auto bad = server.client().Put(("/api/characters/" + id + "/strokes/1/label").c_str(),
                                   server.auth(), R"({"type": "no-such"})", "application/json");
    ASSERT_TRUE(bad);
    EXPECT_EQ(bad->status, 400);
    auto missing = server.client().Put(("/api/characters/" + id + "/strokes/99/label").c_str(),
                                       server.auth(), R"({"type": "横"})", "application/json");
    ASSERT_TRUE(missing);
    EXPECT_EQ(missing->status, 404);
    auto put =
        server.client().Put(("/api/characters/" + id + "/strokes/1/label").c_str(), server.auth(),
                            R"({"type": "横折钩", "teacher": "Ms Li"})", "application/json");
    ASSERT_TRUE(put);
    ASSERT_EQ(put->status, 200) << put->body;
    EXPECT_EQ(json::parse(put->body)["teacher"]["type"], "横折钩");
    job_id = server.post("/api/jobs", {{"character", id}}, 201)["id"];
  }
  RunningServer restarted(data_dir_);
  const json character = restarted.get("/api/characters/" + id);
  EXPECT_EQ(character["strokes"][1]["teacher"]["teacher"], "Ms Li");
  EXPECT_EQ(character["strokes"][1]["teacher"]["type"], "横折钩");
  EXPECT_TRUE(character["strokes"][0]["teacher"].is_null());
  EXPECT_EQ(restarted.get("/api/jobs/" + job_id)["state"], "planned");
}

TEST_F(ServerTest, GestureImportMakesAStyleJobsCanUse) {
  RunningServer server(data_dir_);
  const std::string pen =
      readFile(std::string(SHUFA_SOURCE_DIR) + "/tests/data/gesture/pen_stroke.json");
  httplib::MultipartFormDataItems items = {{"file", pen, "pen_stroke.json", "application/json"},
                                           {"style", "mine", "", ""},
                                           {"type", "横", "", ""}};
  auto result = server.client().Post("/api/gestures", server.auth(), items);
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 201) << result->body;
  const json stored = json::parse(result->body);
  ASSERT_EQ(stored["points"].size(), 15u);
  EXPECT_EQ(stored["points"][0], json::parse("[0.0, 0.0]"));
  // The pen stroke runs to the right: a horizontal.
  EXPECT_GT(stored["points"][14][0].get<double>(), 0);
  const json styles = server.get("/api/styles");
  bool listed = false;
  for (const auto& style : styles["styles"]) listed |= style["name"] == "mine";
  EXPECT_TRUE(listed) << styles;
  // A style of demonstrated strokes only writes the types it holds; one started from a
  // built-in style (copied into the data directory first) writes every character.
  const std::string id = server.upload(kYongPng)["id"];
  server.post("/api/jobs", {{"character", id}, {"style", "mine"}}, 422);
  items = {{"file", pen, "pen_stroke.json", "application/json"},
           {"style", "kai-bold", "", ""},
           {"type", "横", "", ""}};
  result = server.client().Post("/api/gestures", server.auth(), items);
  ASSERT_TRUE(result);
  ASSERT_EQ(result->status, 201) << result->body;
  EXPECT_GT(json::parse(result->body)["types"].get<int>(), 20);
  EXPECT_TRUE(fs::exists(data_dir_ / "styles" / "kai-bold.json"));
  const json job = server.post("/api/jobs", {{"character", id}, {"style", "kai-bold"}}, 201);
  EXPECT_EQ(job["preflight"]["ok"], true) << job["preflight"];
  // A file that is no gesture, and a missing type, are refused with a reason.
  items = {{"file", "garbage,,\n1,2", "g.csv", "text/csv"},
           {"style", "mine", "", ""},
           {"type", "横", "", ""}};
  result = server.client().Post("/api/gestures", server.auth(), items);
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 400) << result->body;
  items = {{"file", pen, "pen_stroke.json", "application/json"}, {"style", "mine", "", ""}};
  result = server.client().Post("/api/gestures", server.auth(), items);
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 400) << result->body;
  EXPECT_TRUE(json::parse(result->body).contains("error"));
}

TEST(ServerOptionsTest, NoAuthOnlyOnLoopback) {
  EXPECT_TRUE(isLoopback("127.0.0.1"));
  EXPECT_TRUE(isLoopback("localhost"));
  EXPECT_FALSE(isLoopback("0.0.0.0"));
  ServerOptions options;
  options.host = "0.0.0.0";
  options.no_auth = true;
  options.data_dir = fs::temp_directory_path() / "shufa-server-noauth";
  EXPECT_THROW(App app(options), std::runtime_error);
  fs::remove_all(options.data_dir);
}

}  // namespace
}  // namespace shufa::server
