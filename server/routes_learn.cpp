// Training data and models: data sets (teacher labels, imports; JSON and libsvm text),
// classifier training in the background with cross-validation, and the active model.
#include <fstream>

#include "core/vocabulary.hpp"
#include "learn/dataset.hpp"
#include "pipeline/result_json.hpp"
#include "style/style.hpp"

#include "app_impl.hpp"
#include "requests.hpp"

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kTeacher = "teacher";
constexpr int kModelsListed = 100;
constexpr int kMaxQueuedModels = 3;
constexpr size_t kMaxTrainingStrokes = 300000;  // the corpus set is 32,284

void requireKnownTypes(const std::vector<learn::LabeledStroke>& strokes) {
  const auto& known = style::knownTypes();
  for (size_t i = 0; i < strokes.size(); ++i) {
    if (std::find(known.begin(), known.end(), strokes[i].type) == known.end())
      throw HttpError(
          400, "stroke " + std::to_string(i) + ": unknown stroke type \"" + strokes[i].type + "\"");
  }
}

/// The stroke vocabulary: the five classes with the cnchar stroke each stands for, and
/// cnchar's types, most frequent first, each with its class (null for compound strokes).
json taxonomyJson() {
  json classes = json::array();
  for (const auto& name : core::paperClasses())
    classes.push_back({{"name", name}, {"primitive", core::primitiveOf(name)}});
  json types = json::array();
  for (const auto& name : core::strokeTypes()) {
    const auto five = core::paperClassOf(name);
    types.push_back({{"name", name}, {"class", five ? json(*five) : json()}});
  }
  return {{"classes", classes}, {"types", types}};
}

/// The stored row: the trainer writes every change there.
json modelJson(const ModelRow& row, bool active) {
  const json report = row.report_json.empty() ? json::object() : json::parse(row.report_json);
  json model = {{"id", row.id},
                {"name", row.name},
                {"state", nameOf(row.state)},
                {"progress", row.progress},
                {"stage", row.stage},
                {"params", json::parse(row.params_json)},
                {"strokes", report.value("strokes", 0)},
                {"classes", report.value("classes", json::array())},
                {"cv", report.value("cv", json())},
                {"cv_error", report.value("cv_error", json())},
                {"support_vectors", report.value("support_vectors", json())},
                {"training_seconds", report.value("training_seconds", json())},
                {"error", row.error},
                {"active", active},
                {"created_at", row.created_at},
                {"finished_at", row.finished_at}};
  return model;
}

json defaultModelJson(bool active) {
  json model = {{"id", "default"},   {"name", "Built-in (corpus, top 3,500)"},
                {"state", "done"},   {"progress", 1},
                {"stage", "done"},   {"params", json::object()},
                {"strokes", json()}, {"classes", json::array()},
                {"cv", json()},      {"error", ""},
                {"active", active},  {"created_at", ""},
                {"finished_at", ""}};
  // The build's training report, when it is there.
  const fs::path report_file = fs::path(learn::defaultClassifierPath()).replace_extension(".json");
  if (fs::exists(report_file)) {
    try {
      const json report = json::parse(readFileBytes(report_file));
      model["strokes"] = report.value("strokes", json());
      model["classes"] = report.value("classes", json::array());
      model["params"] = {{"c", report.value("c", json())},
                         {"gamma", report.value("gamma", json())},
                         {"labels", report.value("labels", json())}};
    } catch (const json::exception&) {
    }
  }
  return model;
}

}  // namespace

void App::Impl::addLearnRoutes() {
  // Every stroke a teacher labelled that has its features stored, under the latest label.
  const auto teacherStrokes = [this] {
    std::map<std::string, std::map<int, std::string>> labels;
    for (const auto& label : store.allLabels())
      labels[label.character_id][label.stroke] = label.type;
    std::vector<learn::LabeledStroke> strokes;
    for (const auto& [character, by_stroke] : labels) {
      const auto row = store.character(character);
      if (!row) continue;
      const auto stored = pipeline::storedReadingOf(json::parse(row->result_json));
      for (const auto& [stroke, type] : by_stroke) {
        const auto features = stored.features_by_stroke.find(stroke);
        if (features == stored.features_by_stroke.end()) continue;
        strokes.push_back({features->second, type, character, "teacher"});
      }
    }
    return strokes;
  };
  const auto datasetStrokes = [this, teacherStrokes](const std::string& id) {
    if (id == kTeacher) return teacherStrokes();
    const auto row = store.dataset(id);
    if (!row) throw HttpError(404, "no data set " + id);
    return learn::datasetFromJson(json::parse(row->content_json), "data set " + id);
  };

  guard(Method::kGet, "/api/taxonomy", [](const httplib::Request&, httplib::Response& response) {
    sendJson(response, taxonomyJson());
  });
  guard(Method::kGet, "/api/datasets",
        [this, teacherStrokes](const httplib::Request&, httplib::Response& response) {
          json list = json::array();
          list.push_back(
              {{"id", kTeacher}, {"name", "Teacher labels"}, {"strokes", teacherStrokes().size()}});
          for (const auto& row : store.datasets()) {
            list.push_back({{"id", row.id},
                            {"name", row.name},
                            {"strokes", row.strokes},
                            {"created_at", row.created_at}});
          }
          sendJson(response, {{"datasets", list}});
        });
  guard(Method::kGet, std::string("/api/datasets/(teacher|[0-9a-f]{16})"),
        [datasetStrokes](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          const auto strokes = datasetStrokes(id);
          const std::string format =
              request.has_param("format") ? request.get_param_value("format") : "json";
          const json document = learn::datasetToJson(strokes, id);
          if (format == "json") {
            response.set_header("Content-Disposition",
                                "attachment; filename=\"shufa-" + id + ".json\"");
            return sendJson(response, document);
          }
          if (format != "libsvm") throw HttpError(400, "format is json or libsvm");
          const auto classes = document["classes"].get<std::vector<std::string>>();
          response.set_header("X-Shufa-Classes", json(classes).dump(-1, ' ', true));
          response.set_header("Content-Disposition",
                              "attachment; filename=\"shufa-" + id + ".libsvm\"");
          response.set_content(learn::toLibsvmText(strokes, classes), "text/plain");
        });
  guard(Method::kPost, "/api/datasets",
        [this](const httplib::Request& request, httplib::Response& response) {
          if (!request.is_multipart_form_data() || !request.has_file("file"))
            throw HttpError(400, "send the data set as multipart field \"file\"");
          const auto file = request.get_file_value("file");
          std::string name = formField(request, "name");
          if (name.empty()) name = file.filename.empty() ? "imported" : safeFileName(file.filename);
          if (name.size() > 200) throw HttpError(400, "\"name\" is at most 200 bytes");
          if (!isValidUtf8(name)) throw HttpError(400, "\"name\" must be UTF-8 text");
          std::vector<learn::LabeledStroke> strokes;
          try {
            const std::string classes_text = formField(request, "classes");
            if (classes_text.empty()) {
              const json document = parseUserJson(
                  file.content, "the data set file (for libsvm text, send \"classes\" too)");
              strokes = learn::datasetFromJson(document, name);
              for (auto& s : strokes) s.source = "import";
            } else {
              const json classes = parseUserJson(classes_text, "\"classes\"");
              if (!classes.is_array() || classes.empty())
                throw HttpError(400, "\"classes\" must be a JSON array of stroke type names");
              for (const auto& c : classes)
                if (!c.is_string()) throw HttpError(400, "\"classes\" holds names (strings)");
              strokes = learn::fromLibsvmText(file.content, classes.get<std::vector<std::string>>(),
                                              name, "import");
            }
          } catch (const learn::ClassifyError& error) {
            throw HttpError(400, error.what());
          }
          if (strokes.empty()) throw HttpError(400, "the data set has no strokes");
          requireKnownTypes(strokes);
          DatasetRow row;
          row.name = name;
          row.strokes = static_cast<int>(strokes.size());
          row.content_json = learn::datasetToJson(strokes, name).dump();
          row.id = store.addDataset(row);
          sendJson(response,
                   {{"id", row.id},
                    {"name", name},
                    {"strokes", row.strokes},
                    {"created_at", store.dataset(row.id)->created_at}},
                   201);
        });
  guard(Method::kDelete, std::string("/api/datasets/(teacher|[0-9a-f]{16})"),
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          if (id == kTeacher)
            throw HttpError(409, "the teacher data set is the labels themselves: relabel instead");
          if (!store.deleteDataset(id)) throw HttpError(404, "no data set " + id);
          sendJson(response, {{"deleted", id}});
        });

  const auto modelAnswer = [this](const std::string& id) {
    if (id == "default") return defaultModelJson(activeModelId() == "default");
    const auto row = store.model(id);
    if (!row) throw HttpError(404, "no model " + id);
    return modelJson(*row, activeModelId() == id);
  };
  guard(Method::kPost, "/api/models",
        [this, datasetStrokes](const httplib::Request& request, httplib::Response& response) {
          const json body = parseBody(request);
          const ModelRequest request_body = readModelRequest(body);
          TrainingRequest training;
          training.labels = request_body.label_set;
          training.svm.c = request_body.svm.c;
          training.svm.gamma = request_body.svm.gamma;
          training.folds = request_body.folds;
          const std::string& labels = request_body.labels;
          const std::string& base = request_body.base;
          const std::vector<std::string>& datasets = request_body.datasets;
          std::string name = request_body.name;
          // Trainings run one at a time and a libsvm solve cannot be interrupted: a bounded queue.
          int waiting = 0;
          for (const auto& row : store.models(kModelsListed)) waiting += !isFinal(row.state);
          if (waiting >= kMaxQueuedModels)
            throw HttpError(409, std::to_string(waiting) +
                                     " models are queued or training: wait, or cancel one");
          // Read now, on this thread, so that the training thread holds no reference to the
          // store; the corpus set (a large file) is read there.
          std::vector<learn::LabeledStroke> strokes;
          for (const auto& id : datasets) {
            const auto more = datasetStrokes(id);
            strokes.insert(strokes.end(), more.begin(), more.end());
          }
          if (strokes.size() > kMaxTrainingStrokes)
            throw HttpError(422, std::to_string(strokes.size()) + " strokes: at most " +
                                     std::to_string(kMaxTrainingStrokes) + " are trained on");
          const std::string corpus_file = learn::defaultCorpusDatasetPath();
          if (base == "corpus" && !fs::exists(corpus_file))
            throw HttpError(
                409, "this build's corpus data set is missing: train with \"base\": \"none\"");
          if (base == "none" &&
              learn::datasetClasses(learn::withLabels(strokes, training.labels)).size() < 2)
            throw HttpError(422,
                            "training needs labelled strokes of at least two types; label more "
                            "strokes or add the corpus (\"base\": \"corpus\")");
          if (name.empty())
            name =
                (base == "corpus" ? "corpus + " : "") + std::to_string(strokes.size()) + " strokes";
          ModelRow row;
          row.name = name;
          row.params_json =
              json{{"labels", labels},        {"c", training.svm.c}, {"gamma", training.svm.gamma},
                   {"folds", training.folds}, {"base", base},        {"datasets", datasets}}
                  .dump();
          row.stage = "queued";
          row.id = store.addModel(row);
          training.model_id = row.id;
          training.model_path = modelsDir() / (row.id + ".model");
          training.gather = [strokes = std::move(strokes), corpus_file, base] {
            std::vector<learn::LabeledStroke> all = strokes;
            if (base == "corpus") {
              std::ifstream in(corpus_file);
              const auto corpus = learn::datasetFromJson(json::parse(in), corpus_file);
              all.insert(all.end(), corpus.begin(), corpus.end());
            }
            return all;
          };
          trainer->enqueue(std::move(training));
          sendJson(response, modelJson(*store.model(row.id), false), 202);
        });
  guard(Method::kGet, "/api/models", [this](const httplib::Request&, httplib::Response& response) {
    const std::string active = activeModelId();
    json list = json::array();
    for (const auto& row : store.models(kModelsListed))
      list.push_back(modelJson(row, active == row.id));
    list.push_back(defaultModelJson(active == "default"));
    sendJson(response, {{"active", active}, {"models", list}});
  });
  guard(Method::kGet, std::string("/api/models/(default|[0-9a-f]{16})"),
        [modelAnswer](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, modelAnswer(request.matches[1]));
        });
  guard(Method::kGet, std::string("/api/models/") + kIdPattern + "/events",
        [this, modelAnswer](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          if (!store.model(id)) throw HttpError(404, "no model " + id);
          eventStream(response, "model", [modelAnswer, id] { return modelAnswer(id); });
        });
  guard(Method::kPost, std::string("/api/models/(default|[0-9a-f]{16})/activate"),
        [this, modelAnswer](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          std::string path;
          if (id == "default") {
            path = learn::defaultClassifierPath();
            if (!fs::exists(path)) throw HttpError(409, "this build has no default model");
          } else {
            const auto row = store.model(id);
            if (!row) throw HttpError(404, "no model " + id);
            if (row->state != ModelState::kDone) {
              throw HttpError(
                  409, "model " + id + " is " + std::string(nameOf(row->state)) + ", not done");
            }
            path = (modelsDir() / (id + ".model")).string();
          }
          try {
            activateAndRemember(id, path);
          } catch (const learn::ClassifyError& error) {
            // The client named a model, not a file of the server's.
            throw HttpError(409, "model " + id + " cannot be loaded: " +
                                     withoutPath(error.what(), path, "its file"));
          }
          sendJson(response, modelAnswer(id));
        });
  guard(Method::kPost, std::string("/api/models/") + kIdPattern + "/cancel",
        [this, modelAnswer](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          if (!store.model(id)) throw HttpError(404, "no model " + id);
          if (!trainer->cancel(id)) throw HttpError(409, "model " + id + " is not training");
          sendJson(response, modelAnswer(id));
        });
}

}  // namespace shufa::server
