// Gestures (demonstrated strokes, recorded in the browser or imported from files) and the
// styles they make.
#include <algorithm>
#include <chrono>
#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include "gesture/gesture.hpp"
#include "style/style.hpp"

#include "app_impl.hpp"

namespace shufa::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json pointsJson(const std::vector<cv::Point2d>& points) {
  json list = json::array();
  for (const auto& p : points) list.push_back({p.x, p.y});
  return list;
}

std::vector<cv::Point2d> pointsOf(const json& list) {
  std::vector<cv::Point2d> points;
  for (const auto& p : list) points.emplace_back(p[0].get<double>(), p[1].get<double>());
  return points;
}

/// The user's style file, if there is one.
std::optional<style::Style> userStyle(const fs::path& dir, const std::string& name) {
  const fs::path file = dir / (name + ".json");
  if (!fs::exists(file)) return std::nullopt;
  return style::readStyle(file.string());
}

bool isCurrent(const GestureRow& gesture, const std::optional<style::Style>& style) {
  if (!style) return false;
  const auto found = style->strokes.find(gesture.type);
  return found != style->strokes.end() &&
         pointsJson(found->second.points).dump() == json::parse(gesture.points_json).dump();
}

json gestureJson(const GestureRow& g, bool current) {
  return {{"id", g.id},
          {"style", g.style},
          {"type", g.type},
          {"source", g.source},
          {"samples", g.samples},
          {"points", json::parse(g.points_json)},
          {"created_at", g.created_at},
          {"current", current}};
}

std::string safeExtension(const std::string& filename) {
  // The readers pick the format by the file's extension: keep a safe one.
  std::string extension = fs::path(filename).extension().string();
  if (!std::regex_match(extension, std::regex("\\.[A-Za-z0-9]{1,10}"))) extension = ".csv";
  return extension;
}

constexpr int kMaxStyles = 64;

int countStyleFiles(const fs::path& dir) {
  if (!fs::is_directory(dir)) return 0;
  int count = 0;
  for (const auto& entry : fs::directory_iterator(dir))
    count += entry.path().extension() == ".json" && entry.path().filename().string()[0] != '.';
  return count;
}

}  // namespace

void App::Impl::addStyleRoutes() {
  const auto importGesture = [this](const httplib::Request& request) {
    if (!request.is_multipart_form_data() || !request.has_file("file")) {
      throw HttpError(
          400, "send the gesture file as multipart field \"file\", with \"style\" and \"type\"");
    }
    const auto file = request.get_file_value("file");
    const std::string style_name = formField(request, "style"), type = formField(request, "type");
    if (!style::isValidStyleName(style_name))
      throw HttpError(400, "\"style\" must be a plain name");
    double extent = 0;
    if (const std::string text = formField(request, "extent"); !text.empty()) {
      char* end = nullptr;
      extent = std::strtod(text.c_str(), &end);
      if (*end != '\0' || !(extent > 0) || !std::isfinite(extent)) {
        throw HttpError(400, "\"extent\" must be a positive number");
      }
    }
    const fs::path scratch = store.dataDir() / "tmp";
    fs::create_directories(scratch);
    const fs::path temporary =
        scratch /
        ("gesture-" + std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id())) +
         "-" + std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()) +
         safeExtension(file.filename));
    {
      std::ofstream out(temporary, std::ios::binary);
      out << file.content;
      if (!out) throw StoreError(temporary.string() + ": cannot be written");
    }
    struct RemoveAtExit {
      fs::path path;
      ~RemoveAtExit() {
        std::error_code ignored;
        fs::remove(path, ignored);
      }
    } remove_temporary{temporary};
    try {
      const gesture::Trajectory trajectory = gesture::importFile(temporary.string());
      const std::string source =
          (file.filename.empty() ? std::string("upload") : safeFileName(file.filename)) + " (" +
          trajectory.source + ")";
      const std::vector<cv::Point2d> path = gesture::planarPath(trajectory);
      // A stroke that never leaves its first point has no shape to map onto anything.
      if (std::none_of(path.begin(), path.end(),
                       [&](const cv::Point2d& p) { return cv::norm(p - path.front()) > 1e-9; }))
        throw HttpError(400, "the gesture does not move: all its points are the same");
      std::lock_guard lock(styles_mutex);
      // Every style file is read for GET /api/styles: the number of new ones is bounded.
      if (!fs::exists(stylesDir() / (style_name + ".json")) &&
          countStyleFiles(stylesDir()) >= kMaxStyles)
        throw HttpError(409, "at most " + std::to_string(kMaxStyles) +
                                 " styles of one's own: add the gesture to an existing style");
      const style::Style stored = style::storeDemonstratedStroke(stylesDir().string(), style_name,
                                                                 type, path, extent, source);
      GestureRow row;
      row.style = style_name;
      row.type = type;
      row.source = source;
      row.samples = static_cast<int>(trajectory.samples.size());
      row.path_json = json{{"path", pointsJson(path)}, {"extent", extent}}.dump();
      // As the file holds them (rounded), so that isCurrent compares like with like.
      row.points_json =
          pointsJson(userStyle(stylesDir(), style_name)->strokes.at(type).points).dump();
      row.id = store.addGesture(row);
      row.created_at = store.gesture(row.id)->created_at;
      json answer = gestureJson(row, true);
      answer["types"] = stored.strokes.size();
      return answer;
    } catch (const gesture::GestureError& error) {
      // Name the file the client sent, not the server's scratch copy of it.
      std::string message = error.what();
      for (size_t at; (at = message.find(temporary.string())) != std::string::npos;)
        message.replace(
            at, temporary.string().size(),
            file.filename.empty() ? std::string("upload") : safeFileName(file.filename));
      throw HttpError(400, message);
    } catch (const style::StyleError& error) {
      throw HttpError(400, error.what());
    }
  };
  guard(Method::kPost, "/api/gestures",
        [importGesture](const httplib::Request& request, httplib::Response& response) {
          sendJson(response, importGesture(request), 201);
        });
  guard(Method::kGet, "/api/gestures",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string style_name =
              request.has_param("style") ? request.get_param_value("style") : "";
          if (!style_name.empty() && !style::isValidStyleName(style_name))
            throw HttpError(400, "\"style\" must be a plain name");
          std::map<std::string, std::optional<style::Style>> styles;
          json list = json::array();
          std::lock_guard lock(styles_mutex);
          for (const auto& row :
               store.gestures(style_name, intParam(request, "limit", 200, 1, 1000))) {
            if (!styles.count(row.style)) styles[row.style] = userStyle(stylesDir(), row.style);
            list.push_back(gestureJson(row, isCurrent(row, styles[row.style])));
          }
          sendJson(response, {{"gestures", list}});
        });
  guard(Method::kGet, std::string("/api/gestures/") + kIdPattern,
        [this](const httplib::Request& request, httplib::Response& response) {
          const auto row = store.gesture(request.matches[1]);
          if (!row) throw HttpError(404, "no gesture " + std::string(request.matches[1]));
          std::lock_guard lock(styles_mutex);
          json answer = gestureJson(*row, isCurrent(*row, userStyle(stylesDir(), row->style)));
          answer["path"] = json::parse(row->path_json)["path"];
          sendJson(response, answer);
        });
  guard(Method::kDelete, std::string("/api/gestures/") + kIdPattern,
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string id = request.matches[1];
          std::lock_guard lock(styles_mutex);
          const auto row = store.gesture(id);
          if (!row) throw HttpError(404, "no gesture " + id);
          const bool current = isCurrent(*row, userStyle(stylesDir(), row->style));
          store.deleteGesture(id);
          std::optional<style::Style> style = userStyle(stylesDir(), row->style);
          if (current) {
            std::optional<GestureRow> previous;
            for (const auto& other : store.gestures(row->style, 1000)) {
              if (other.type == row->type) {
                previous = other;
                break;
              }
            }
            if (previous) {
              const json stored = json::parse(previous->path_json);
              style = style::storeDemonstratedStroke(
                  stylesDir().string(), row->style, row->type, pointsOf(stored["path"]),
                  stored["extent"].get<double>(), previous->source);
            } else {
              style = style::forgetDemonstratedStroke(stylesDir().string(), row->style, row->type);
            }
          }
          json types = json::array();
          if (style)
            for (const auto& [type, stroke] : style->strokes) types.push_back(type);
          sendJson(response, {{"deleted", id}, {"style", row->style}, {"types", types}});
        });
  guard(Method::kGet, "/api/styles", [this](const httplib::Request&, httplib::Response& response) {
    json list = json::array();
    std::set<std::string> seen;
    for (const fs::path& dir : {stylesDir(), fs::path(style::builtinStylesDir())}) {
      if (!fs::is_directory(dir)) continue;
      for (const auto& entry : fs::directory_iterator(dir)) {
        if (entry.path().extension() != ".json") continue;
        const std::string name = entry.path().stem().string();
        if (!style::isValidStyleName(name) || !seen.insert(name).second) continue;
        try {
          const style::Style s = style::readStyle(entry.path().string());
          json types = json::array();
          for (const auto& [type, stroke] : s.strokes) types.push_back(type);
          list.push_back({{"name", name},
                          {"description", s.description},
                          {"types", types},
                          {"builtin", dir != stylesDir()}});
        } catch (const std::exception&) {
          continue;  // a broken user file does not hide the others
        }
      }
    }
    sendJson(response, {{"styles", list}});
  });
  guard(Method::kGet, "/api/styles/([A-Za-z0-9_-]{1,64})",
        [this](const httplib::Request& request, httplib::Response& response) {
          const std::string name = request.matches[1];
          const fs::path user = stylesDir() / (name + ".json");
          const fs::path builtin = fs::path(style::builtinStylesDir()) / (name + ".json");
          const bool is_user = fs::exists(user);
          if (!is_user && !fs::exists(builtin)) throw HttpError(404, "no style " + name);
          style::Style s;
          try {
            s = style::readStyle((is_user ? user : builtin).string());
          } catch (const style::StyleError& error) {
            throw HttpError(422, error.what());
          }
          json strokes = json::array();
          for (const auto& [type, stroke] : s.strokes) {
            strokes.push_back({{"type", type},
                               {"points", pointsJson(stroke.points)},
                               {"width", stroke.width},
                               {"source", stroke.source}});
          }
          sendJson(response, {{"name", name},
                              {"description", s.description},
                              {"builtin", !is_user},
                              {"strokes", strokes}});
        });
}

}  // namespace shufa::server
