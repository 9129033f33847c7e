// JSON request bodies as the routes read them: parseUserJson (depth and number limits),
// parseBody, the typed field readers with the keys the routes use, the job and model
// request readers, data set imports (JSON documents and libsvm text), and the JSON the
// server sends back. A bad body must come out as HttpError (400) or the engine's own
// documented error, never as another exception or a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "http_util.hpp"
#include "learn/dataset.hpp"
#include "requests.hpp"

// After the engine's headers: httplib's system headers break Eigen's templates under clang.
#include <httplib.h>

using namespace shufa;
using nlohmann::json;

namespace {

void readFields(const json& body) {
  for (const char* key : {"type", "teacher", "name", "url", "character", "style", "arm"}) {
    try {
      (void)server::stringField(body, key, "");
    } catch (const server::HttpError&) {
    }
  }
  try {
    (void)server::numberField(body, "c", 32, 1e-6, 1e6);
  } catch (const server::HttpError&) {
  }
  try {
    (void)server::planParamsFromBody(body);
  } catch (const server::HttpError&) {
  }
  try {
    (void)server::readModelRequest(body);
  } catch (const server::HttpError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 64 * 1024) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  httplib::Request request;
  request.body = text;
  try {
    const json body = server::parseBody(request);
    readFields(body);
    (void)server::dumpJson(body);
  } catch (const server::HttpError&) {
  }
  // POST /api/datasets: a JSON document, or libsvm text with its classes.
  try {
    const json document = server::parseUserJson(text, "the data set file");
    (void)learn::datasetToJson(learn::datasetFromJson(document, "fuzz"), "fuzz");
  } catch (const server::HttpError&) {
  } catch (const learn::ClassifyError&) {
  }
  try {
    (void)learn::fromLibsvmText(text, {"heng", "shu", "pie", "dian", "zhe"}, "fuzz", "import");
  } catch (const learn::ClassifyError&) {
  }
  (void)server::isValidUtf8(text);
  (void)server::safeFileName(text);
  return 0;
}
