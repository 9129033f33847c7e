#include "app.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>
#include <numbers>
#include <optional>
#include <regex>
#include <set>
#include <thread>

#include "armsim/simulator.hpp"
#include "control/plan.hpp"
#include "decompose/decompose.hpp"
#include "gesture/gesture.hpp"
#include "job_runner.hpp"
#include "learn/classify.hpp"
#include "learn/result_json.hpp"
#include "order/order.hpp"
#include "storage/store.hpp"
#include "style/style.hpp"

// Last: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's templates.
#include <httplib.h>

#ifndef SHUFA_WEB_DIR
#define SHUFA_WEB_DIR "web"
#endif
#ifndef SHUFA_ARMS_DIR
#define SHUFA_ARMS_DIR "assets/arms"
#endif
#ifndef SHUFA_VERSION
#define SHUFA_VERSION "0.1.0"
#endif

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kId = "([0-9a-f]{16})";

/// An HTTP error with its status: thrown by handlers, answered as {"error": ...}.
struct HttpError : std::runtime_error {
  HttpError(int status, const std::string& message) : std::runtime_error(message), status(status) {}
  int status;
};

void sendJson(httplib::Response& response, const json& body, int status = 200) {
  response.status = status;
  response.set_content(body.dump(), "application/json");
}

void sendError(httplib::Response& response, int status, const std::string& message) {
  sendJson(response, {{"error", message}}, status);
}

json parseBody(const httplib::Request& request) {
  if (request.body.empty()) return json::object();
  try {
    json body = json::parse(request.body);
    if (!body.is_object()) throw HttpError(400, "the request body must be a JSON object");
    return body;
  } catch (const json::parse_error& error) {
    throw HttpError(400, std::string("malformed JSON: ") + error.what());
  }
}

std::string stringField(const json& body, const char* key, const std::string& fallback) {
  if (!body.contains(key) || body[key].is_null()) return fallback;
  if (!body[key].is_string()) throw HttpError(400, std::string("\"") + key + "\" must be a string");
  return body[key].get<std::string>();
}

/// The stored document's file names made into this character's URLs.
json withUrls(json document, const std::string& id) {
  const std::string base = "/api/characters/" + id + "/files/";
  const auto url = [&](json& field) {
    if (field.is_string()) field = base + field.get<std::string>();
  };
  url(document["overlay"]);
  if (document.contains("stages")) url(document["stages"]["binary"]);
  for (auto& stroke : document["strokes"]) url(stroke["mask"]);
  for (auto& character : document["characters"]) {
    for (auto& stroke : character["strokes"]) url(stroke["mask"]);
  }
  document["id"] = id;
  document["image"] = "/api/characters/" + id + "/image";
  return document;
}

std::string imageExtension(const std::string& bytes) {
  if (bytes.rfind("\x89PNG", 0) == 0) return ".png";
  if (bytes.rfind("\xFF\xD8", 0) == 0) return ".jpg";
  if (bytes.rfind("BM", 0) == 0) return ".bmp";
  if (bytes.rfind("RIFF", 0) == 0) return ".webp";
  if (bytes.rfind("II", 0) == 0 || bytes.rfind("MM", 0) == 0) return ".tif";
  return ".img";
}

std::vector<unsigned char> pngBytes(const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes)) throw std::runtime_error("cannot encode a PNG");
  return bytes;
}

bool constantTimeEqual(const std::string& a, const std::string& b) {
  unsigned char difference = a.size() == b.size() ? 0 : 1;
  const std::string& longer = a.size() >= b.size() ? a : b;
  for (size_t i = 0; i < longer.size(); ++i) {
    difference |= static_cast<unsigned char>((i < a.size() ? a[i] : 0) ^ (i < b.size() ? b[i] : 0));
  }
  return difference == 0;
}

json jobJson(const JobRow& row, const std::optional<JobStatus>& live) {
  json plan = row.plan_json.empty() ? json::object() : json::parse(row.plan_json);
  plan.erase("gcode");
  plan.erase("first_q_deg");
  plan["id"] = row.id;
  plan["character"] = row.character_id;
  plan["style"] = row.style;
  plan["arm"] = row.arm;
  plan["state"] = live ? live->state : row.state;
  plan["progress"] = live ? live->progress : row.progress;
  plan["error"] = live ? live->error : row.error;
  plan["last_acked_line"] = live ? live->last_acked_line : row.last_acked_line;
  plan["position_deg"] = live ? json(live->position_deg) : json::array();
  plan["created_at"] = row.created_at;
  plan["updated_at"] = row.updated_at;
  return plan;
}

/// Each character's cell on the board: [u, v, side] in millimetres.
json cellsJson(const control::Layout& layout, const std::vector<control::BoardStroke>& strokes) {
  int characters = 0;
  for (const auto& stroke : strokes) characters = std::max(characters, stroke.character + 1);
  json cells = json::array();
  for (int c = 0; c < characters; ++c) {
    const cv::Point2d corner = control::cellCorner(layout, c);
    cells.push_back({corner.x, corner.y, layout.cell_mm});
  }
  return cells;
}

}  // namespace

bool isLoopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

struct App::Impl {
  ServerOptions options;
  Store store;
  std::string token;
  bool token_created = false;
  std::optional<learn::StrokeClassifier> classifier;
  std::optional<order::StrokeOrderModel> order_model;
  std::unique_ptr<armsim::Simulator> simulator;
  std::string controller_url;
  std::unique_ptr<JobRunner> runner;
  httplib::Server http;
  std::mutex decompose_mutex;  // one decomposition at a time: bounds memory on 2 cores

  explicit Impl(ServerOptions given) : options(std::move(given)), store(options.data_dir) {
    if (options.no_auth && !isLoopback(options.host)) {
      throw std::runtime_error("--no-auth is allowed only on loopback, not on " + options.host);
    }
    token = store.token(&token_created);
    store.failInterruptedJobs();
    if (fs::exists(learn::defaultClassifierPath())) {
      classifier = learn::StrokeClassifier::load(learn::defaultClassifierPath());
    }
    order_model = order::StrokeOrderModel::load(order::defaultModelPath());
    controller_url = options.controller_url;
    if (controller_url.empty()) {
      armsim::SimulatorOptions sim;
      sim.time_scale = options.armsim_time_scale;
      simulator = std::make_unique<armsim::Simulator>(sim);
      simulator->start();
      controller_url = "tcp://127.0.0.1:" + std::to_string(simulator->port());
    } else {
      dispatch::parseTransportUrl(controller_url);
    }
    runner = std::make_unique<JobRunner>(controller_url, [this](const std::string& id,
                                                                const JobStatus& status) {
      try {
        store.updateJob(id, status.state, status.progress, status.error, status.last_acked_line);
      } catch (const std::exception& error) {
        std::cerr << "shufa-server: job " << id << ": " << error.what() << "\n";
      }
    });
    routes();
  }

  fs::path webDir() const {
    return options.web_dir.empty() ? fs::path(SHUFA_WEB_DIR) : options.web_dir;
  }

  void routes();
  enum class Method { kGet, kPost, kPut };
  void guard(Method method, const std::string& pattern,
             std::function<void(const httplib::Request&, httplib::Response&)> handler);
  json decomposeUpload(const httplib::Request& request);
  json characterJson(const std::string& id);
  json planJob(const json& body);
  json importGesture(const httplib::Request& request);
  std::vector<control::CharacterInput> charactersOf(const json& document,
                                                    const std::vector<LabelRow>& labels);
};

/// Registers a handler that answers HttpError, engine and storage errors as JSON.
void App::Impl::guard(Method method, const std::string& pattern,
                      std::function<void(const httplib::Request&, httplib::Response&)> handler) {
  auto wrapped = [handler](const httplib::Request& request, httplib::Response& response) {
    try {
      handler(request, response);
    } catch (const HttpError& error) {
      sendError(response, error.status, error.what());
    } catch (const decompose::DecomposeError& error) {
      sendError(response, 422, error.what());
    } catch (const StoreError& error) {
      sendError(response, 503, error.what());
    } catch (const std::exception& error) {
      sendError(response, 500, error.what());
    }
  };
  switch (method) {
    case Method::kGet:
      http.Get(pattern, wrapped);
      break;
    case Method::kPost:
      http.Post(pattern, wrapped);
      break;
    case Method::kPut:
      http.Put(pattern, wrapped);
      break;
  }
}

json App::Impl::decomposeUpload(const httplib::Request& request) {
  std::string bytes;
  if (request.is_multipart_form_data()) {
    if (!request.has_file("image"))
      throw HttpError(400, "multipart upload without an \"image\" field");
    bytes = request.get_file_value("image").content;
  } else {
    bytes = request.body;
  }
  if (bytes.empty()) {
    throw HttpError(400, "no image: send it as multipart field \"image\" or as the raw body");
  }
  const std::vector<unsigned char> data(bytes.begin(), bytes.end());
  std::lock_guard lock(decompose_mutex);
  decompose::DecomposeParams params;
  cv::Mat image;
  try {
    image = decompose::decodeImage(data, params);
  } catch (const decompose::DecomposeError& error) {
    throw HttpError(400, error.what());
  }
  decompose::PageDecomposition page = decompose::decomposePage(image, params);
  std::vector<std::vector<learn::Prediction>> predictions;
  std::map<std::string, std::vector<unsigned char>> files;
  for (size_t c = 0; c < page.characters.size(); ++c) {
    auto& character = page.characters[c];
    order::orderStrokes(character, order_model ? &*order_model : nullptr);
    if (classifier) predictions.push_back(learn::classifyStrokes(character, *classifier));
    for (size_t s = 0; s < character.strokes.size(); ++s) {
      files[learn::maskFileName(learn::characterPrefix(c), s)] =
          pngBytes(character.strokes[s].mask_input);
    }
  }
  files["binary.png"] = pngBytes(page.page.ink);
  files["overlay.png"] = pngBytes(decompose::renderOverlay(image, page.characters));
  json document = learn::pageJson(page, predictions, [](const std::string& name) { return name; });
  document["method"] = "bridges";
  document["order"] = "model";
  const std::string id = store.addCharacter(data, imageExtension(bytes), document.dump(), files);
  return characterJson(id);
}

json App::Impl::characterJson(const std::string& id) {
  const auto row = store.character(id);
  if (!row) throw HttpError(404, "no character " + id);
  json document = withUrls(json::parse(row->result_json), id);
  document["created_at"] = row->created_at;
  std::map<int, LabelRow> latest;
  for (const auto& label : store.labels(id)) latest[label.stroke] = label;
  for (auto& stroke : document["strokes"]) {
    const int index = stroke.value("index", -1);
    if (const auto found = latest.find(index); found != latest.end()) {
      const auto& l = found->second;
      const auto five = learn::paperClassOf(l.type);
      stroke["teacher"] = {{"type", l.type},
                           {"label", five ? json(*five) : json()},
                           {"teacher", l.teacher},
                           {"at", l.at}};
    } else {
      stroke["teacher"] = nullptr;
    }
  }
  return document;
}

std::vector<control::CharacterInput> App::Impl::charactersOf(const json& document,
                                                             const std::vector<LabelRow>& labels) {
  std::map<int, std::string> teacher_types;
  for (const auto& label : labels) teacher_types[label.stroke] = label.type;
  std::vector<control::CharacterInput> characters;
  for (const auto& character : document.at("characters")) {
    control::CharacterInput input;
    const auto& box = character.at("box");
    input.box_px = {box[0].get<double>(), box[1].get<double>(), box[2].get<double>(),
                    box[3].get<double>()};
    const bool first = character.value("index", 0) == 0;
    for (const auto& stroke : character.at("strokes")) {
      control::StrokeInput s;
      for (const auto& p : stroke.at("skeleton")) s.skeleton_px.emplace_back(p[0], p[1]);
      for (const auto& w : stroke.at("width")) s.width_px.push_back(w.get<double>());
      if (stroke["type"].is_string()) s.type = stroke["type"].get<std::string>();
      const int index = stroke.value("index", -1);
      if (first && teacher_types.count(index)) s.type = teacher_types[index];
      if (!s.skeleton_px.empty()) input.strokes.push_back(std::move(s));
    }
    characters.push_back(std::move(input));
  }
  return characters;
}

json App::Impl::planJob(const json& body) {
  const std::string character_id = stringField(body, "character", "");
  if (character_id.empty()) throw HttpError(400, "\"character\" (an id) is required");
  const auto row = store.character(character_id);
  if (!row) throw HttpError(404, "no character " + character_id);
  const std::string style_name = stringField(body, "style", "kai-mean");
  const std::string arm_name = stringField(body, "arm", "paper-4dof");
  if (!style::isValidStyleName(style_name) || !style::isValidStyleName(arm_name)) {
    throw HttpError(400, "style and arm are plain names (letters, digits, - and _)");
  }
  const std::string style_file =
      style::findStyleFile(style_name, (store.dataDir() / "styles").string());
  if (!fs::exists(style_file)) throw HttpError(404, "no style " + style_name);
  const fs::path arm_file = fs::path(SHUFA_ARMS_DIR) / (arm_name + ".json");
  if (!fs::exists(arm_file)) throw HttpError(404, "no arm " + arm_name);
  const style::Style style = style::readStyle(style_file);
  const control::Arm arm = control::readArm(arm_file.string());
  control::PlanParams params;
  if (body.contains("layout")) {
    const json& layout = body["layout"];
    if (!layout.is_object()) throw HttpError(400, "\"layout\" must be an object");
    if (layout.contains("cell_mm")) {
      if (!layout["cell_mm"].is_number() || !(layout["cell_mm"].get<double>() > 0) ||
          layout["cell_mm"].get<double>() > 2000) {
        throw HttpError(400, "layout.cell_mm must be a number in (0, 2000]");
      }
      params.layout.cell_mm = layout["cell_mm"].get<double>();
    }
    if (layout.contains("at")) {
      const json& at = layout["at"];
      if (!at.is_array() || at.size() != 2 || !at[0].is_number() || !at[1].is_number()) {
        throw HttpError(400, "layout.at must be [u, v] in millimetres");
      }
      params.layout.first_cell_mm = {at[0].get<double>(), at[1].get<double>()};
    }
    if (layout.contains("column"))
      params.layout.column = layout["column"].is_boolean() && layout["column"].get<bool>();
  }
  control::JobPlan plan;
  try {
    plan = control::planJob(charactersOf(json::parse(row->result_json), store.labels(character_id)),
                            style, arm, params);
  } catch (const control::PlanError& error) {
    throw HttpError(422, error.what());
  }
  json strokes = json::array();
  for (const auto& stroke : plan.strokes) {
    json points = json::array();
    for (const auto& p : stroke.points_mm) points.push_back({p.x, p.y});
    strokes.push_back({{"character", stroke.character},
                       {"stroke", stroke.stroke},
                       {"type", stroke.type},
                       {"points_mm", points},
                       {"depth_mm", stroke.depth_mm}});
  }
  json preflight = {{"ok", plan.preflight.ok}, {"message", plan.preflight.message}};
  if (!plan.preflight.ok) {
    preflight["board_mm"] = {plan.preflight.board_mm.x, plan.preflight.board_mm.y};
  }
  json stored = {{"preflight", preflight},
                 {"duration_s", plan.program.duration_s},
                 {"board",
                  {{"strokes", strokes},
                   {"cell_mm", params.layout.cell_mm},
                   {"cells", cellsJson(params.layout, plan.strokes)}}}};
  if (plan.preflight.ok) {
    const auto lines = control::toGcode(arm, plan.program);
    stored["lines"] = lines.size();
    stored["gcode"] = lines;
    json first_q = json::array();
    for (double q : plan.program.waypoints.front().q_rad)
      first_q.push_back(q * 180 / std::numbers::pi);
    stored["first_q_deg"] = first_q;
  } else {
    stored["lines"] = 0;
  }
  JobRow job;
  job.character_id = character_id;
  job.style = style_name;
  job.arm = arm_name;
  job.plan_json = stored.dump();
  const std::string id = store.addJob(job);
  const auto saved = store.job(id);
  return jobJson(*saved, std::nullopt);
}

json App::Impl::importGesture(const httplib::Request& request) {
  if (!request.is_multipart_form_data() || !request.has_file("file")) {
    throw HttpError(
        400, "send the gesture file as multipart field \"file\", with \"style\" and \"type\"");
  }
  const auto field = [&](const char* name) {
    return request.has_file(name) ? request.get_file_value(name).content : std::string();
  };
  const auto file = request.get_file_value("file");
  const std::string style_name = field("style"), type = field("type");
  if (!style::isValidStyleName(style_name)) throw HttpError(400, "\"style\" must be a plain name");
  double extent = 0;
  if (const std::string text = field("extent"); !text.empty()) {
    char* end = nullptr;
    extent = std::strtod(text.c_str(), &end);
    if (*end != '\0' || !(extent > 0) || !std::isfinite(extent)) {
      throw HttpError(400, "\"extent\" must be a positive number");
    }
  }
  // The readers pick the format by the file's extension: keep a safe one.
  std::string extension = fs::path(file.filename).extension().string();
  if (!std::regex_match(extension, std::regex("\\.[A-Za-z0-9]{1,10}"))) extension = ".csv";
  const fs::path scratch = store.dataDir() / "tmp";
  fs::create_directories(scratch);
  const fs::path temporary =
      scratch /
      ("gesture-" + std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id())) + "-" +
       std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()) + extension);
  {
    std::ofstream out(temporary, std::ios::binary);
    out << file.content;
    if (!out) throw StoreError(temporary.string() + ": cannot be written");
  }
  try {
    const gesture::Trajectory trajectory = gesture::importFile(temporary.string());
    const std::string source = (file.filename.empty() ? std::string("upload") : file.filename) +
                               " (" + trajectory.source + ")";
    const style::Style stored =
        style::storeDemonstratedStroke((store.dataDir() / "styles").string(), style_name, type,
                                       gesture::planarPath(trajectory), extent, source);
    fs::remove(temporary);
    json points = json::array();
    for (const auto& p : stored.strokes.at(type).points) points.push_back({p.x, p.y});
    return {{"style", style_name},
            {"type", type},
            {"samples", trajectory.samples.size()},
            {"points", points},
            {"types", stored.strokes.size()}};
  } catch (const gesture::GestureError& error) {
    fs::remove(temporary);
    throw HttpError(400, error.what());
  } catch (const style::StyleError& error) {
    fs::remove(temporary);
    throw HttpError(400, error.what());
  }
}

void App::Impl::routes() {
  http.set_payload_max_length(options.max_upload_bytes);
  http.set_logger([](const httplib::Request& request, const httplib::Response& response) {
    std::cerr << request.method << " " << request.path << " " << response.status << "\n";
  });
  http.set_exception_handler(
      [](const httplib::Request&, httplib::Response& response, std::exception_ptr) {
        sendError(response, 500, "internal error");
      });
  http.set_error_handler([](const httplib::Request& request, httplib::Response& response) {
    if (!response.body.empty()) return;
    const std::string message = response.status == 404   ? "not found: " + request.path
                                : response.status == 413 ? "the request body is too large"
                                                         : "request failed";
    sendError(response, response.status, message);
  });
  http.set_pre_routing_handler([this](const httplib::Request& request,
                                      httplib::Response& response) {
    const bool mutating = request.method == "POST" || request.method == "PUT" ||
                          request.method == "DELETE" || request.method == "PATCH";
    if (!mutating || options.no_auth) return httplib::Server::HandlerResponse::Unhandled;
    const std::string header = request.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (header.rfind(prefix, 0) != 0 || !constantTimeEqual(header.substr(prefix.size()), token)) {
      sendError(response, 401, "this route needs the token: Authorization: Bearer TOKEN");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  guard(Method::kGet, "/api/health", [](const httplib::Request&, httplib::Response& response) {
    sendJson(response, {{"ok", true}, {"version", SHUFA_VERSION}});
  });
  guard(Method::kPost, "/api/characters",
        [this](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, decomposeUpload(request), 201);
        });
  guard(Method::kGet, "/api/characters",
        [this](const httplib::Request& request, httplib::Response& response) {
          const int limit = std::clamp(
              request.has_param("limit") ? std::atoi(request.get_param_value("limit").c_str()) : 50,
              1, 500);
          const int offset = std::max(0, request.has_param("offset")
                                             ? std::atoi(request.get_param_value("offset").c_str())
                                             : 0);
          json list = json::array();
          for (const auto& row : store.characters(limit, offset)) {
            const json document = json::parse(row.result_json);
            list.push_back({{"id", row.id},
                            {"created_at", row.created_at},
                            {"strokes", document["strokes"].size()},
                            {"image", "/api/characters/" + row.id + "/image"}});
          }
          sendJson(response, {{"characters", list}});
        });
  guard(Method::kGet, std::string("/api/characters/") + kId,
        [this](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, characterJson(request.matches[1]));
        });
  guard(Method::kGet, std::string("/api/characters/") + kId + "/image",
        [this](const httplib::Request& request, httplib::Response& response) {
          const auto row = store.character(request.matches[1]);
          if (!row) throw HttpError(404, "no character " + std::string(request.matches[1]));
          std::ifstream in(store.characterDir(row->id) / row->image_name, std::ios::binary);
          std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
          const std::string ext = fs::path(row->image_name).extension().string();
          response.set_content(bytes, ext == ".png"   ? "image/png"
                                      : ext == ".jpg" ? "image/jpeg"
                                                      : "application/octet-stream");
        });
  guard(Method::kGet, std::string("/api/characters/") + kId + "/files/([A-Za-z0-9_]+\\.png)",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1], name = request.matches[2];
          if (!store.character(id)) throw HttpError(404, "no character " + id);
          const fs::path path = store.characterDir(id) / name;
          std::ifstream in(path, std::ios::binary);
          if (!in) throw HttpError(404, "no file " + name + " for character " + id);
          std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
          response.set_content(bytes, "image/png");
        });
  guard(Method::kPut, std::string("/api/characters/") + kId + "/strokes/([0-9]{1,4})/label",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          const int index = std::stoi(request.matches[2]);
          const auto row = store.character(id);
          if (!row) throw HttpError(404, "no character " + id);
          const json document = json::parse(row->result_json);
          if (index >= static_cast<int>(document["strokes"].size())) {
            throw HttpError(404, "character " + id + " has no stroke " + std::to_string(index));
          }
          const json body = parseBody(request);
          const std::string type = stringField(body, "type", "");
          const auto& known = style::knownTypes();
          if (std::find(known.begin(), known.end(), type) == known.end()) {
            throw HttpError(400, "unknown stroke type \"" + type + "\"");
          }
          const std::string teacher = stringField(body, "teacher", "");
          if (teacher.size() > 200) throw HttpError(400, "\"teacher\" is at most 200 bytes");
          store.addLabel({id, index, type, teacher, ""});
          sendJson(response, characterJson(id)["strokes"][index]);
        });
  guard(Method::kPost, "/api/jobs",
        [this](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, planJob(parseBody(request)), 201);
        });
  guard(Method::kGet, "/api/jobs", [this](const httplib::Request&, httplib::Response& response) {
    json list = json::array();
    for (const auto& row : store.jobs(100)) list.push_back(jobJson(row, runner->status(row.id)));
    sendJson(response, {{"jobs", list}});
  });
  guard(Method::kGet, std::string("/api/jobs/") + kId,
        [this](const httplib::Request& request, httplib::Response& response) {
          const auto row = store.job(request.matches[1]);
          if (!row) throw HttpError(404, "no job " + std::string(request.matches[1]));
          sendJson(response, jobJson(*row, runner->status(row->id)));
        });
  // Server-Sent Events: the job as GET /api/jobs/{id} shows it, whenever it changes (at most
  // every 0.2 s, and every 5 s as a heartbeat), until it is done, failed or cancelled.
  guard(Method::kGet, std::string("/api/jobs/") + kId + "/events",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          if (!store.job(id)) throw HttpError(404, "no job " + id);
          auto last = std::make_shared<std::string>();
          auto quiet_since = std::make_shared<std::chrono::steady_clock::time_point>();
          response.set_header("Cache-Control", "no-cache");
          response.set_chunked_content_provider(
              "text/event-stream", [this, id, last, quiet_since](size_t, httplib::DataSink& sink) {
                for (;;) {
                  const auto row = store.job(id);
                  if (!row) return false;
                  const json job = jobJson(*row, runner->status(id));
                  std::string state = job.value("state", "");
                  std::string text = job.dump();
                  const auto now = std::chrono::steady_clock::now();
                  if (text != *last || now - *quiet_since > std::chrono::seconds(5)) {
                    *last = text;
                    *quiet_since = now;
                    const std::string event = "event: job\ndata: " + text + "\n\n";
                    if (!sink.write(event.data(), event.size())) return false;
                    if (state == "done" || state == "failed" || state == "cancelled") {
                      sink.done();
                      return true;
                    }
                    return true;  // called again for the next event
                  }
                  if (!sink.is_writable()) return false;
                  std::this_thread::sleep_for(std::chrono::milliseconds(200));
                }
              });
        });
  guard(Method::kPost, std::string("/api/jobs/") + kId + "/(dispatch|pause|resume|cancel)",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1], action = request.matches[2];
          const auto row = store.job(id);
          if (!row) throw HttpError(404, "no job " + id);
          if (action == "dispatch") {
            const json plan = json::parse(row->plan_json);
            if (!plan["preflight"]["ok"].get<bool>()) {
              throw HttpError(409, "the job failed preflight: " +
                                       plan["preflight"]["message"].get<std::string>());
            }
            if (row->state != "planned")
              throw HttpError(409, "the job is " + row->state + ", not planned");
            std::string why;
            const control::Arm arm =
                control::readArm((fs::path(SHUFA_ARMS_DIR) / (row->arm + ".json")).string());
            control::JointProgram first;
            first.waypoints.resize(1);
            for (double deg : plan.at("first_q_deg")) {
              first.waypoints[0].q_rad.push_back(deg * std::numbers::pi / 180);
            }
            const auto check = [arm, first](const std::vector<double>& position_deg) {
              std::vector<double> position_rad;
              for (double deg : position_deg) position_rad.push_back(deg * std::numbers::pi / 180);
              const auto result = control::checkFirstMove(arm, first, position_rad);
              return result.ok ? std::string() : result.message;
            };
            if (!runner->start(id, plan["gcode"].get<std::vector<std::string>>(), check, &why)) {
              throw HttpError(409, why);
            }
            store.updateJob(id, "running", 0, "", -1);
            sendJson(response, jobJson(*store.job(id), runner->status(id)), 202);
            return;
          }
          const bool ok = action == "pause"    ? runner->pause(id)
                          : action == "resume" ? runner->resume(id)
                                               : runner->cancel(id);
          if (!ok) throw HttpError(409, "cannot " + action + " job " + id + " now");
          sendJson(response, jobJson(*store.job(id), runner->status(id)));
        });
  guard(Method::kPost, "/api/gestures",
        [this](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, importGesture(request), 201);
        });
  guard(Method::kPost, "/api/stop", [this](const httplib::Request&, httplib::Response& response) {
    sendJson(response, {{"stopped", runner->stopAll()}});
  });
  guard(Method::kGet, "/api/styles", [this](const httplib::Request&, httplib::Response& response) {
    json list = json::array();
    std::set<std::string> seen;
    for (const fs::path& dir : {store.dataDir() / "styles", fs::path(style::builtinStylesDir())}) {
      if (!fs::is_directory(dir)) continue;
      for (const auto& entry : fs::directory_iterator(dir)) {
        if (entry.path().extension() != ".json") continue;
        const std::string name = entry.path().stem().string();
        if (!style::isValidStyleName(name) || !seen.insert(name).second) continue;
        try {
          const style::Style s = style::readStyle(entry.path().string());
          json types = json::array();
          for (const auto& [type, stroke] : s.strokes) types.push_back(type);
          list.push_back({{"name", name}, {"description", s.description}, {"types", types}});
        } catch (const std::exception&) {
          continue;  // a broken user file does not hide the others
        }
      }
    }
    sendJson(response, {{"styles", list}});
  });
  guard(Method::kGet, "/api/arms", [](const httplib::Request&, httplib::Response& response) {
    json list = json::array();
    for (const auto& entry : fs::directory_iterator(SHUFA_ARMS_DIR)) {
      if (entry.path().extension() != ".json") continue;
      try {
        const control::Arm arm = control::readArm(entry.path().string());
        json curve = json::array();
        for (const auto& [width, depth] : arm.pen.width_to_depth_mm)
          curve.push_back({width, depth});
        list.push_back({{"name", entry.path().stem().string()},
                        {"description", arm.description},
                        {"joints", arm.joints.size()},
                        {"pen",
                         {{"lift_mm", arm.pen.lift_mm},
                          {"depth_mm", arm.pen.depth_mm},
                          {"max_depth_mm", arm.pen.max_depth_mm},
                          {"width_to_depth_mm", curve}}}});
      } catch (const std::exception&) {
        continue;
      }
    }
    sendJson(response, {{"arms", list}});
  });
  guard(Method::kGet, "/api/controller",
        [this](const httplib::Request&, httplib::Response& response) {
          json body = {
              {"url", controller_url}, {"builtin", simulator != nullptr}, {"busy", runner->busy()}};
          if (simulator) {
            const auto position = simulator->position_deg();
            body["position_deg"] = std::vector<double>(position.begin(), position.end());
          }
          sendJson(response, body);
        });
  if (fs::is_directory(webDir())) http.set_mount_point("/", webDir().string());
}

App::App(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
App::~App() { stop(); }

int App::bind() {
  const auto& o = impl_->options;
  if (o.port == 0) {
    const int port = impl_->http.bind_to_any_port(o.host);
    if (port <= 0) throw std::runtime_error("cannot bind " + o.host);
    return port;
  }
  if (!impl_->http.bind_to_port(o.host, o.port)) {
    throw std::runtime_error("cannot bind " + o.host + ":" + std::to_string(o.port));
  }
  return o.port;
}

void App::listen() { impl_->http.listen_after_bind(); }
void App::stop() {
  if (impl_) impl_->http.stop();
}
const std::string& App::token() const { return impl_->token; }
bool App::tokenCreated() const { return impl_->token_created; }
const std::string& App::controllerUrl() const { return impl_->controller_url; }

}  // namespace shufa::server
