// Characters: upload and decomposition, stage files, teacher labels, the labeling queue.

#include <algorithm>
#include <chrono>

#include "codec/codec.hpp"
#include "decompose/decompose.hpp"
#include "decompose/params.hpp"
#include "pipeline/read_page.hpp"
#include "pipeline/result_json.hpp"
#include "style/style.hpp"

#include "app_impl.hpp"

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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

json teacherJson(const LabelRow& label) {
  const auto five = core::paperClassOf(label.type);
  return {{"type", label.type},
          {"label", five ? json(*five) : json()},
          {"teacher", label.teacher},
          {"at", label.at}};
}

}  // namespace

nlohmann::json App::Impl::characterJson(const std::string& id, std::optional<json> stored) {
  const auto row = store.character(id);
  if (!row) throw HttpError(404, "no character " + id);
  json document = withUrls(stored ? std::move(*stored) : json::parse(row->result_json), id);
  document["created_at"] = row->created_at;
  std::map<int, LabelRow> latest;
  for (const auto& label : store.labels(id)) latest[label.stroke] = label;
  for (auto& stroke : document["strokes"]) {
    const auto found = latest.find(stroke.value("index", -1));
    stroke["teacher"] = found != latest.end() ? teacherJson(found->second) : json();
  }
  return document;
}

void App::Impl::addCharacterRoutes() {
  const auto decomposeUpload = [this](const httplib::Request& request) {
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
    // The paper's method beside the default, as the CLI's --method: ?method= or a form field.
    std::string method_name = request.get_param_value("method");
    if (request.is_multipart_form_data() && request.has_file("method")) {
      method_name = request.get_file_value("method").content;
    }
    decompose::DecomposeParams params;
    try {
      params.method = decompose::parseMethod(method_name.empty() ? "bridges" : method_name);
    } catch (const decompose::DecomposeError& error) {
      throw HttpError(400, error.what());
    }
    const std::vector<unsigned char> data(bytes.begin(), bytes.end());
    // Named, not bound: a lambda below captures them (clang 14 cannot capture bindings).
    const auto active = activeClassifier();
    const auto& model = active.first;
    const auto& model_id = active.second;
    // A slot for the computing only: the store's syncs wait on the disk, not on a core.
    pipeline::EncodedReading encoded = [&] {
      const FairSlots::Hold slot = decompose_slots.acquire();
      // The budget runs from the start of the work, not of the wait for a slot, and covers
      // decoding and encoding too.
      params.deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(options.decompose_budget_s));
      cv::Mat image;
      try {
        image = decompose::decodeImage(data, params);
      } catch (const decompose::DecomposeError& error) {
        throw HttpError(400, error.what());
      }
      const pipeline::PageReading reading =
          pipeline::readPage(image, params, {order_model ? &*order_model : nullptr, model.get()});
      return pipeline::encodeReading(image, reading, params, model_id);
    }();
    const std::string id =
        store.addCharacter(data, codec::extensionOf(data), encoded.document.dump(), encoded.files);
    return characterJson(id, std::move(encoded.document));
  };
  guard(Method::kPost, "/api/characters",
        [decomposeUpload](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, decomposeUpload(request), 201);
        });
  guard(Method::kGet, "/api/characters",
        [this](const httplib::Request& request, httplib::Response& response) {
          const int limit = intParam(request, "limit", 50, 1, 500);
          const int offset = intParam(request, "offset", 0, 0, 1 << 30);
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
  guard(Method::kGet, std::string("/api/characters/") + kIdPattern,
        [this](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, characterJson(request.matches[1]));
        });
  guard(Method::kGet, std::string("/api/characters/") + kIdPattern + "/image",
        [this](const httplib::Request& request, httplib::Response& response) {
          const auto row = store.character(request.matches[1]);
          if (!row) throw HttpError(404, "no character " + std::string(request.matches[1]));
          const std::string ext = fs::path(row->image_name).extension().string();
          response.set_content(readFileBytes(store.characterDir(row->id) / row->image_name),
                               ext == ".png"   ? "image/png"
                               : ext == ".jpg" ? "image/jpeg"
                                               : "application/octet-stream");
        });
  guard(Method::kGet, std::string("/api/characters/") + kIdPattern + "/files/([A-Za-z0-9_]+\\.png)",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1], name = request.matches[2];
          if (!store.character(id)) throw HttpError(404, "no character " + id);
          const auto bytes = store.characterFile(id, name);
          if (!bytes) throw HttpError(404, "no file " + name + " for character " + id);
          response.set_content(std::string(bytes->begin(), bytes->end()), "image/png");
        });
  guard(Method::kPut, std::string("/api/characters/") + kIdPattern + "/strokes/([0-9]{1,4})/label",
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
  // The teacher's work list: unlabelled strokes of every character, least confident first.
  guard(Method::kGet, "/api/labeling",
        [this](const httplib::Request& request, httplib::Response& response) {
          const int limit = intParam(request, "limit", 20, 0, 500);
          std::set<std::pair<std::string, int>> labelled;
          for (const auto& label : store.allLabels())
            labelled.insert({label.character_id, label.stroke});
          long total = 0, done = 0;
          json queue = json::array();
          for (const auto& row : store.characters(1 << 30, 0)) {
            const json document = json::parse(row.result_json);
            for (const auto& stroke : document["strokes"]) {
              ++total;
              const int index = stroke.value("index", -1);
              if (labelled.count({row.id, index})) {
                ++done;
                continue;
              }
              const std::string base = "/api/characters/" + row.id;
              queue.push_back(
                  {{"character", row.id},
                   {"index", index},
                   {"type", stroke.value("type", json())},
                   {"label", stroke.value("label", json())},
                   // No classifier: no type, no confidence.
                   {"confidence",
                    stroke["confidence"].is_number() ? stroke["confidence"].get<double>() : 0.0},
                   {"mask", base + "/files/" + stroke.value("mask", "")},
                   {"image", base + "/image"}});
            }
          }
          std::stable_sort(queue.begin(), queue.end(), [](const json& a, const json& b) {
            return a["confidence"].get<double>() < b["confidence"].get<double>();
          });
          if (queue.size() > static_cast<size_t>(limit))
            queue.erase(queue.begin() + limit, queue.end());
          sendJson(response, {{"total", total}, {"labelled", done}, {"next", queue}});
        });
}

}  // namespace shufa::server
