// shufa-server's teaching routes over real HTTP: gestures and styles, the labeling queue,
// data sets, training models in the background and activating them, the controller setting.
#include <opencv2/imgcodecs.hpp>

#include <set>

#include "corpus/corpus.hpp"
#include "order/order.hpp"
#include "server/running_server.hpp"

namespace shufa::server {
namespace {

using nlohmann::json;
using test_support::kYongPng;
using test_support::readFile;
using test_support::RunningServer;
using test_support::ServerTest;
namespace fs = std::filesystem;

/// A character of the top 3,500 rendered from its outlines, as PNG bytes.
std::string characterPng(const std::string& character) {
  static const corpus::Corpus corpus(corpus::defaultSources());
  std::vector<unsigned char> bytes;
  cv::imencode(".png", corpus.render(character, 160).outline_image, bytes);
  return {bytes.begin(), bytes.end()};
}

json postGesture(RunningServer& server, const std::string& style, const std::string& type,
                 const std::string& extent, int expected = 201) {
  const std::string pen =
      readFile(std::string(SHUFA_SOURCE_DIR) + "/tests/data/gesture/pen_stroke.json");
  httplib::MultipartFormDataItems items = {{"file", pen, "recording.json", "application/json"},
                                           {"style", style, "", ""},
                                           {"type", type, "", ""}};
  if (!extent.empty()) items.push_back({"extent", extent, "", ""});
  auto result = server.client().Post("/api/gestures", server.auth(), items);
  EXPECT_TRUE(result);
  if (!result) return {};
  EXPECT_EQ(result->status, expected) << result->body;
  return json::parse(result->body);
}

json styleStroke(RunningServer& server, const std::string& style, const std::string& type) {
  const json document = server.get("/api/styles/" + style);
  for (const auto& stroke : document["strokes"])
    if (stroke["type"] == type) return stroke;
  return nullptr;
}

json waitForModel(RunningServer& server, const std::string& id, double seconds = 60) {
  json model;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    model = server.get("/api/models/" + id);
    const std::string state = model.value("state", "");
    if (state == "done" || state == "failed" || state == "cancelled") return model;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return model;
}

TEST_F(ServerTest, GesturesAreListedAndDeletingTheCurrentOneFallsBack) {
  RunningServer server(data_dir_);
  const json first = postGesture(server, "mine", "横", "");
  const json second = postGesture(server, "mine", "横", "50");  // another size: other points
  ASSERT_NE(first["points"], second["points"]);
  json list = server.get("/api/gestures?style=mine")["gestures"];
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0]["id"], second["id"]);  // newest first
  EXPECT_EQ(list[0]["current"], true);
  EXPECT_EQ(list[1]["current"], false);
  EXPECT_EQ(styleStroke(server, "mine", "横")["points"], list[0]["points"]);
  const json detail = server.get("/api/gestures/" + first["id"].get<std::string>());
  EXPECT_GT(detail["path"].size(), 2u);
  EXPECT_EQ(detail["samples"], first["samples"]);

  // Deleting the current gesture brings the one before back into the style.
  server.del("/api/gestures/" + second["id"].get<std::string>(), 200);
  list = server.get("/api/gestures?style=mine")["gestures"];
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0]["current"], true);
  EXPECT_EQ(styleStroke(server, "mine", "横")["points"], list[0]["points"]);
  // Deleting the last one leaves a style of demonstrations without the type...
  const json gone = server.del("/api/gestures/" + first["id"].get<std::string>(), 200);
  EXPECT_EQ(gone["types"], json::array());
  EXPECT_TRUE(styleStroke(server, "mine", "横").is_null());
  server.del("/api/gestures/" + first["id"].get<std::string>(), 404);

  // ...and gives a built-in style its shipped stroke back.
  const json shipped = styleStroke(server, "kai-mean", "横");
  ASSERT_FALSE(shipped.is_null());
  const json mine = postGesture(server, "kai-mean", "横", "");
  EXPECT_EQ(server.get("/api/styles/kai-mean")["builtin"], false);
  EXPECT_NE(styleStroke(server, "kai-mean", "横")["points"], shipped["points"]);
  server.del("/api/gestures/" + mine["id"].get<std::string>(), 200);
  EXPECT_EQ(styleStroke(server, "kai-mean", "横")["points"], shipped["points"]);

  server.get("/api/styles/no-such-style", 404);
  server.get("/api/gestures?style=../etc", 400);
  server.get("/api/gestures/0123456789abcdef", 404);
}

TEST_F(ServerTest, LabelingQueueHasEveryUnlabelledStrokeLeastConfidentFirst) {
  RunningServer server(data_dir_);
  const json a = server.upload(kYongPng);
  const json b = server.upload(characterPng("十"));
  const size_t strokes = a["strokes"].size() + b["strokes"].size();
  json queue = server.get("/api/labeling?limit=100");
  EXPECT_EQ(queue["total"], strokes);
  EXPECT_EQ(queue["labelled"], 0);
  ASSERT_EQ(queue["next"].size(), strokes);
  for (size_t i = 1; i < queue["next"].size(); ++i) {
    EXPECT_LE(queue["next"][i - 1]["confidence"].get<double>(),
              queue["next"][i]["confidence"].get<double>());
  }
  const json first = queue["next"][0];
  auto mask = server.client().Get(first["mask"].get<std::string>().c_str());
  ASSERT_TRUE(mask);
  EXPECT_EQ(mask->status, 200);
  EXPECT_EQ(mask->body.substr(1, 3), "PNG");
  const std::string path = "/api/characters/" + first["character"].get<std::string>() +
                           "/strokes/" + std::to_string(first["index"].get<int>()) + "/label";
  server.put(path, {{"type", "竖"}}, 200);
  queue = server.get("/api/labeling?limit=2");
  EXPECT_EQ(queue["labelled"], 1);
  EXPECT_EQ(queue["total"], strokes);
  ASSERT_EQ(queue["next"].size(), 2u);
  for (const auto& item : queue["next"])
    EXPECT_FALSE(item["character"] == first["character"] && item["index"] == first["index"]);
}

TEST_F(ServerTest, DatasetsExportAndImportAsJsonAndLibsvm) {
  RunningServer server(data_dir_);
  const std::string id = server.upload(kYongPng)["id"];
  server.put("/api/characters/" + id + "/strokes/0/label", {{"type", "点"}}, 200);
  server.put("/api/characters/" + id + "/strokes/1/label", {{"type", "横折钩"}}, 200);
  server.put("/api/characters/" + id + "/strokes/1/label", {{"type", "横"}}, 200);  // latest wins
  const json exported = server.get("/api/datasets/teacher");
  ASSERT_EQ(exported["strokes"].size(), 2u);
  EXPECT_EQ(exported["classes"], json({"横", "点"}));
  EXPECT_EQ(exported["strokes"][1]["type"], "横");
  EXPECT_EQ(exported["strokes"][0]["features"].size(), 28u);

  auto libsvm = server.client().Get("/api/datasets/teacher?format=libsvm");
  ASSERT_TRUE(libsvm);
  ASSERT_EQ(libsvm->status, 200);
  EXPECT_EQ(json::parse(libsvm->get_header_value("X-Shufa-Classes")), exported["classes"]);
  // 点 is the second class, 横 the first.
  EXPECT_EQ(libsvm->body.rfind("2 1:", 0), 0u) << libsvm->body.substr(0, 30);
  EXPECT_NE(libsvm->body.find("\n1 1:"), std::string::npos);

  httplib::MultipartFormDataItems items = {{"file", libsvm->body, "teacher.libsvm", "text/plain"},
                                           {"classes", exported["classes"].dump(), "", ""},
                                           {"name", "from libsvm", "", ""}};
  auto imported = server.client().Post("/api/datasets", server.auth(), items);
  ASSERT_TRUE(imported);
  ASSERT_EQ(imported->status, 201) << imported->body;
  const std::string dataset = json::parse(imported->body)["id"];
  const json back = server.get("/api/datasets/" + dataset);
  ASSERT_EQ(back["strokes"].size(), 2u);
  for (size_t s = 0; s < 2; ++s) {
    EXPECT_EQ(back["strokes"][s]["type"], exported["strokes"][s]["type"]);
    for (size_t f = 0; f < 28; ++f) {
      EXPECT_NEAR(back["strokes"][s]["features"][f].get<double>(),
                  exported["strokes"][s]["features"][f].get<double>(), 1e-8);
    }
  }
  items = {{"file", exported.dump(), "teacher.json", "application/json"}};
  imported = server.client().Post("/api/datasets", server.auth(), items);
  ASSERT_TRUE(imported);
  EXPECT_EQ(imported->status, 201) << imported->body;
  EXPECT_EQ(server.get("/api/datasets")["datasets"].size(), 3u);

  // Refused: libsvm without classes, an unknown type, a label beyond the classes, nothing.
  for (const auto& bad : std::vector<httplib::MultipartFormDataItems>{
           {{"file", libsvm->body, "t.libsvm", "text/plain"}},
           {{"file", libsvm->body, "t.libsvm", "text/plain"},
            {"classes", "[\"横\", \"x\"]", "", ""}},
           {{"file", libsvm->body, "t.libsvm", "text/plain"}, {"classes", "[\"横\"]", "", ""}},
           {{"file", "", "empty.json", "application/json"}}}) {
    auto refused = server.client().Post("/api/datasets", server.auth(), bad);
    ASSERT_TRUE(refused);
    EXPECT_EQ(refused->status, 400) << refused->body;
    EXPECT_TRUE(json::parse(refused->body).contains("error"));
  }
  server.del("/api/datasets/teacher", 409);
  server.del("/api/datasets/" + dataset, 200);
  server.del("/api/datasets/" + dataset, 404);
  server.get("/api/datasets/" + dataset, 404);
}

TEST_F(ServerTest, ModelsTrainInTheBackgroundAndTheActiveOneSurvivesARestart) {
  std::string model_id;
  {
    RunningServer server(data_dir_);
    // Nothing labelled yet: without the corpus there is nothing to learn from.
    server.post("/api/models", {{"base", "none"}}, 422);
    server.post("/api/models", {{"labels", "seven"}}, 400);
    server.post("/api/models", {{"c", -1}}, 400);
    server.post("/api/models", {{"folds", 50}}, 400);
    // Teacher labels on four characters: horizontals and verticals only.
    const std::map<std::string, std::vector<std::string>> truth = {
        {"十", {"横", "竖"}},
        {"工", {"横", "竖", "横"}},
        {"土", {"横", "竖", "横"}},
        {"王", {"横", "横", "竖", "横"}}};
    long labelled = 0;
    std::set<int> folds_held;
    auto label = [&](const std::string& character, const std::vector<std::string>& types) {
      const json uploaded = server.upload(characterPng(character));
      ASSERT_EQ(uploaded["strokes"].size(), types.size()) << character;
      const std::string id = uploaded["id"];
      for (size_t s = 0; s < types.size(); ++s) {
        // The order model numbers strokes; label by shape, as a teacher would.
        const auto& points = uploaded["strokes"][s]["points"];
        const double dx = std::abs(points[14][0].get<double>() - points[0][0].get<double>());
        const double dy = std::abs(points[14][1].get<double>() - points[0][1].get<double>());
        server.put("/api/characters/" + id + "/strokes/" + std::to_string(s) + "/label",
                   {{"type", dx > dy ? "横" : "竖"}}, 200);
        ++labelled;
      }
      // Cross-validation holds characters out by their id's fold.
      folds_held.insert(core::foldOf(id, 2));
    };
    for (const auto& [character, types] : truth) label(character, types);
    // Ids are random: another 十 until both folds hold a character, so that the
    // cross-validation below is always run and checked.
    while (folds_held.size() < 2) label("十", truth.at("十"));
    const json queued = server.post(
        "/api/models", {{"base", "none"}, {"folds", 2}, {"gamma", 1}, {"name", "hv"}}, 202);
    model_id = queued["id"];
    EXPECT_EQ(queued["name"], "hv");
    const json model = waitForModel(server, model_id);
    ASSERT_EQ(model["state"], "done") << model;
    EXPECT_EQ(model["progress"], 1.0);
    EXPECT_EQ(model["strokes"], labelled);
    EXPECT_EQ(model["classes"], json({"横", "竖"}));
    ASSERT_TRUE(model["cv"].is_object()) << model;
    long counted = 0;
    const json counts = model["cv"]["confusion"]["counts"];
    for (const auto& row : counts)
      for (const auto& n : row) counted += n.get<long>();
    EXPECT_EQ(counted, labelled);
    EXPECT_GE(model["cv"]["accuracy"].get<double>(), 0.8);
    EXPECT_EQ(server.get("/api/models")["active"], "default");
    server.post("/api/models/" + model_id + "/cancel", json::object(), 409);
    server.post("/api/models/0123456789abcdef/activate", json::object(), 404);
    EXPECT_EQ(server.post("/api/models/" + model_id + "/activate", json::object(), 200)["active"],
              true);
    // New decompositions use it: it only knows two types.
    const json yong = server.upload(kYongPng);
    EXPECT_EQ(yong["model"], model_id);
    for (const auto& stroke : yong["strokes"])
      EXPECT_TRUE(stroke["type"] == "横" || stroke["type"] == "竖") << stroke["type"];
  }
  RunningServer restarted(data_dir_);
  const json models = restarted.get("/api/models");
  EXPECT_EQ(models["active"], model_id);
  EXPECT_EQ(restarted.upload(kYongPng)["model"], model_id);
  restarted.post("/api/models/default/activate", json::object(), 200);
  EXPECT_EQ(restarted.upload(kYongPng)["model"], "default");
}

TEST_F(ServerTest, ModelEventsStreamUntilTrainingEnds) {
  RunningServer server(data_dir_);
  const std::string id = server.upload(characterPng("十"))["id"];
  server.put("/api/characters/" + id + "/strokes/0/label", {{"type", "横"}}, 200);
  server.put("/api/characters/" + id + "/strokes/1/label", {{"type", "竖"}}, 200);
  const std::string model = server.post("/api/models", {{"base", "none"}, {"folds", 0}}, 202)["id"];
  std::string stream;
  auto result = server.client().Get(("/api/models/" + model + "/events").c_str(),
                                    [&](const char* data, size_t length) {
                                      stream.append(data, length);
                                      return true;
                                    });
  ASSERT_TRUE(result);
  EXPECT_EQ(result->get_header_value("Content-Type"), "text/event-stream");
  ASSERT_NE(stream.find("event: model\n"), std::string::npos);
  const size_t last = stream.rfind("data: ");
  const json final_event = json::parse(stream.substr(last + 6, stream.find('\n', last) - last - 6));
  EXPECT_EQ(final_event["state"], "done");
  EXPECT_EQ(final_event["cv"], nullptr);  // folds 0: no cross-validation
}

TEST_F(ServerTest, ControllerIsConfiguredTestedAndRemembered) {
  {
    RunningServer server(data_dir_);
    const json builtin = server.get("/api/controller");
    EXPECT_EQ(builtin["builtin"], true);
    const json test = server.post("/api/controller/test", json::object(), 200);
    EXPECT_EQ(test["ok"], true) << test;
    EXPECT_EQ(test["state"], "Idle");
    EXPECT_GT(test["rx_buffer"].get<int>(), 0);
    EXPECT_EQ(test["position_deg"].size(), 4u);
    server.put("/api/controller", {{"url", "bogus"}}, 400);
    server.put("/api/controller", json::object(), 400);
    // Port 1 on loopback: nothing listens there.
    const json elsewhere = server.put("/api/controller", {{"url", "tcp://127.0.0.1:1"}}, 200);
    EXPECT_EQ(elsewhere["builtin"], false);
    const json failed = server.post("/api/controller/test", json::object(), 200);
    EXPECT_EQ(failed["ok"], false);
    EXPECT_TRUE(failed["error"].is_string());
  }
  RunningServer restarted(data_dir_);
  EXPECT_EQ(restarted.get("/api/controller")["url"], "tcp://127.0.0.1:1");
  EXPECT_EQ(restarted.put("/api/controller", {{"url", "builtin"}}, 200)["builtin"], true);
}

TEST_F(ServerTest, ControllerCannotChangeWhileAJobRuns) {
  RunningServer server(data_dir_, 1);  // real time: the job takes seconds
  const std::string id = server.upload(kYongPng)["id"];
  const std::string job = server.post("/api/jobs", {{"character", id}}, 201)["id"];
  server.post("/api/jobs/" + job + "/dispatch", json::object(), 202);
  server.put("/api/controller", {{"url", "tcp://127.0.0.1:1"}}, 409);
  server.post("/api/controller/test", json::object(), 409);
  server.post("/api/stop", json::object(), 200);
  EXPECT_EQ(server.waitForJob(job, "cancelled")["state"], "cancelled");
  EXPECT_EQ(server.get("/api/controller")["builtin"], true);
}

TEST_F(ServerTest, ArmFilesAreCheckedKeptAndPlannedWith) {
  RunningServer server(data_dir_);
  json arm = json::parse(readFile(std::string(SHUFA_SOURCE_DIR) + "/assets/arms/paper-4dof.json"));
  arm["name"] = "my-arm";
  arm["description"] = "the paper's arm, base limited";
  arm["joints"][0]["max_deg"] = 100;
  const json kept = server.post("/api/arms", arm, 201);
  EXPECT_EQ(kept["builtin"], false);
  EXPECT_NEAR(kept["limits_deg"][0][1].get<double>(), 100, 1e-9);
  bool listed = false;
  const json arms = server.get("/api/arms");
  for (const auto& a : arms["arms"]) listed |= a["name"] == "my-arm";
  EXPECT_TRUE(listed);
  EXPECT_EQ(server.get("/api/arms/my-arm")["joints"][0]["max_deg"], 100);

  const std::string character = server.upload(kYongPng)["id"];
  const json job = server.post("/api/jobs", {{"character", character}, {"arm", "my-arm"}}, 201);
  EXPECT_EQ(job["arm"], "my-arm");
  EXPECT_EQ(job["preflight"]["ok"], true) << job["preflight"];

  // Refused: limits the wrong way round (named by joint), a built-in name, no name.
  json bad = arm;
  bad["name"] = "bad-arm";
  bad["joints"][1]["min_deg"] = 100;
  const json refused = server.post("/api/arms", bad, 400);
  EXPECT_NE(refused["error"].get<std::string>().find("joint 2"), std::string::npos) << refused;
  EXPECT_EQ(refused["error"].get<std::string>().find(".tmp"), std::string::npos) << refused;
  server.get("/api/arms/bad-arm", 404);
  json builtin = arm;
  builtin["name"] = "paper-4dof";
  server.post("/api/arms", builtin, 409);
  arm.erase("name");
  server.post("/api/arms", arm, 400);

  server.del("/api/arms/paper-4dof", 409);
  server.del("/api/arms/my-arm", 200);
  server.del("/api/arms/my-arm", 404);
  // A job planned with an arm that is gone is not dispatched.
  server.post("/api/jobs/" + job["id"].get<std::string>() + "/dispatch", json::object(), 409);
  server.post("/api/jobs", {{"character", character}, {"arm", "my-arm"}}, 404);
}

}  // namespace
}  // namespace shufa::server
