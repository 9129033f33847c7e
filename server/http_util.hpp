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

/// An HTTP error with its status: thrown by handlers, answered as {"error": ...}.
struct HttpError : std::runtime_error {
  HttpError(int status, const std::string& message) : std::runtime_error(message), status(status) {}
  int status;
};

/// Ids in URLs: 16 lowercase hex characters.
inline constexpr const char* kIdPattern = "([0-9a-f]{16})";

void sendJson(httplib::Response& response, const nlohmann::json& body, int status = 200);
void sendError(httplib::Response& response, int status, const std::string& message);

/// The body as a JSON object ({} when empty); HttpError 400 for anything else.
nlohmann::json parseBody(const httplib::Request& request);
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
bool constantTimeEqual(const std::string& a, const std::string& b);

}  // namespace shufa::server
