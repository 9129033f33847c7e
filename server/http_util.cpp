#include "http_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include <httplib.h>

namespace shufa::server {

using nlohmann::json;

std::string dumpJson(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

void sendJson(httplib::Response& response, const json& body, int status) {
  response.status = status;
  response.set_content(dumpJson(body), "application/json");
}

json parseUserJson(const std::string& text, const std::string& what) {
  constexpr int kMaxDepth = 64;
  try {
    return json::parse(text, [&](int depth, json::parse_event_t, json&) {
      if (depth > kMaxDepth)
        throw HttpError(400, what + " is nested deeper than " + std::to_string(kMaxDepth));
      return true;
    });
  } catch (const json::exception& error) {
    throw HttpError(400, "malformed JSON in " + what + ": " + error.what());
  }
}

void sendError(httplib::Response& response, int status, const std::string& message,
               const json& details) {
  json body = details.is_object() ? details : json::object();
  body["error"] = message;
  sendJson(response, body, status);
}

json parseBody(const httplib::Request& request) {
  if (request.body.empty()) return json::object();
  // JSON bodies are requests, not files: the largest (an arm file) is a few kilobytes. A
  // parsed document takes several times its text in memory, so the 20 MiB upload limit is
  // too much here.
  if (request.body.size() > kMaxJsonBodyBytes)
    throw HttpError(
        413, "a JSON request body is at most " + std::to_string(kMaxJsonBodyBytes >> 10) + " KiB");
  json body = parseUserJson(request.body, "the request body");
  if (!body.is_object()) throw HttpError(400, "the request body must be a JSON object");
  return body;
}

std::string stringField(const json& body, const char* key, const std::string& fallback) {
  if (!body.contains(key) || body[key].is_null()) return fallback;
  if (!body[key].is_string()) throw HttpError(400, std::string("\"") + key + "\" must be a string");
  return body[key].get<std::string>();
}

double numberField(const json& body, const char* key, double fallback, double low, double high) {
  if (!body.contains(key) || body[key].is_null()) return fallback;
  const json& value = body[key];
  if (!value.is_number() || !(value.get<double>() >= low) || !(value.get<double>() <= high)) {
    throw HttpError(400, std::string("\"") + key + "\" must be a number in [" + json(low).dump() +
                             ", " + json(high).dump() + "]");
  }
  return value.get<double>();
}

std::string formField(const httplib::Request& request, const char* name) {
  return request.has_file(name) ? request.get_file_value(name).content : std::string();
}

int intParam(const httplib::Request& request, const char* name, int fallback, int low, int high) {
  if (!request.has_param(name)) return fallback;
  const std::string text = request.get_param_value(name);
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0') return fallback;
  return static_cast<int>(std::clamp<long>(value, low, high));
}

std::string readFileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool isValidUtf8(const std::string& text) {
  size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    const int length = c < 0x80         ? 1
                       : (c >> 5) == 6  ? 2
                       : (c >> 4) == 14 ? 3
                       : (c >> 3) == 30 ? 4
                                        : 0;
    if (length == 0 || i + length > text.size()) return false;
    for (int k = 1; k < length; ++k)
      if ((static_cast<unsigned char>(text[i + k]) >> 6) != 2) return false;
    i += length;
  }
  return true;
}

std::string safeFileName(const std::string& name) {
  std::string safe;
  for (const char c : name.substr(0, 100))
    safe.push_back(
        static_cast<unsigned char>(c) >= 0x20 && static_cast<unsigned char>(c) < 0x7f ? c : '_');
  return safe;
}

std::string withoutPath(std::string message, const std::string& path, const std::string& name) {
  if (path.empty()) return message;
  for (size_t at = message.find(path); at != std::string::npos;
       at = message.find(path, at + name.size()))
    message.replace(at, path.size(), name);
  return message;
}

bool constantTimeEqual(const std::string& a, const std::string& b) {
  unsigned char difference = a.size() == b.size() ? 0 : 1;
  const std::string& longer = a.size() >= b.size() ? a : b;
  for (size_t i = 0; i < longer.size(); ++i) {
    difference |= static_cast<unsigned char>((i < a.size() ? a[i] : 0) ^ (i < b.size() ? b[i] : 0));
  }
  return difference == 0;
}

std::string loggable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte <= 0x20 || byte == 0x7f || c == '\\') {
      constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[byte >> 4];
      out += kHex[byte & 15];
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace shufa::server
