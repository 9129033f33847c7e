// Small helpers the route files share: errors as JSON, request bodies, fields, files.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace shufa::server {

/// An HTTP error with its status: thrown by handlers, answered as {"error": ...} and the
/// fields of `details` (what a client can do about it, as {"remedy": "park"}).
struct HttpError : std::runtime_error {
  HttpError(int status, const std::string& message,
            nlohmann::json details = nlohmann::json::object())
      : std::runtime_error(message), status(status), details(std::move(details)) {}
  int status;
  nlohmann::json details;
};

/// Ids in URLs: 16 lowercase hex characters.
inline constexpr const char* kIdPattern = "([0-9a-f]{16})";

void sendJson(httplib::Response& response, const nlohmann::json& body, int status = 200);
void sendError(httplib::Response& response, int status, const std::string& message,
               const nlohmann::json& details = nlohmann::json::object());

/// JSON from a client: HttpError 400 for malformed text, numbers out of range, and nesting
/// deeper than 64 (serializing deeper documents would recurse past the stack). `what` names
/// the text in the message.
nlohmann::json parseUserJson(const std::string& text, const std::string& what);
/// The most a JSON request body (not an upload) may hold.
inline constexpr std::size_t kMaxJsonBodyBytes = 1 << 20;
/// The body as a JSON object ({} when empty); HttpError 400 for anything else, 413 for a
/// body over kMaxJsonBodyBytes.
nlohmann::json parseBody(const httplib::Request& request);
/// JSON text for a client; invalid UTF-8 in stored strings comes out replaced, not thrown.
std::string dumpJson(const nlohmann::json& value);
/// body[key] as a string, `fallback` when absent or null; HttpError 400 for another type.
std::string stringField(const nlohmann::json& body, const char* key, const std::string& fallback);
/// body[key] as a number in [low, high], `fallback` when absent; HttpError 400 otherwise.
double numberField(const nlohmann::json& body, const char* key, double fallback, double low,
                   double high);
/// A multipart field's value, empty when absent.
std::string formField(const httplib::Request& request, const char* name);
/// A query parameter as an integer in [low, high], `fallback` when absent or not a number.
int intParam(const httplib::Request& request, const char* name, int fallback, int low, int high);

std::string readFileBytes(const std::filesystem::path& path);
/// Whether the bytes are valid UTF-8 (multipart fields arrive unchecked).
bool isValidUtf8(const std::string& text);
/// A file name a client sent, kept to printable ASCII (others become '_'), at most 100 bytes.
std::string safeFileName(const std::string& name);
/// An engine message with the server's own file path named as `name` instead: clients
/// learn nothing of the data directory.
std::string withoutPath(std::string message, const std::string& path, const std::string& name);
bool constantTimeEqual(const std::string& a, const std::string& b);
/// A client's word for one log line: control bytes, backslash and space as \xNN, the rest
/// (UTF-8 included) as it came.
std::string loggable(const std::string& text);

}  // namespace shufa::server
