// Controller output, as the streamer reads it: bytes split into lines, each classified,
// status reports parsed into machine and work positions, the lines read as a `$I`, `$#` and
// `$$` answer, and as a job's lines timed. These are total functions (dispatch.hpp): any
// input, never throw.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "dispatch/dispatch.hpp"

using namespace shufa::dispatch;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  // The first byte picks where reads end, as a socket delivers bytes in arbitrary pieces.
  const size_t chunk = size ? 1 + data[0] % 64 : 1;
  LineSplitter splitter(size ? 16 + data[0] * 4 : 1024);
  std::vector<std::string> lines;
  for (size_t at = 0; at < bytes.size(); at += chunk) {
    for (auto& line : splitter.feed(bytes.substr(at, chunk))) lines.push_back(std::move(line));
  }
  std::vector<double> offset;
  for (const auto& line : lines) {
    const Response response = classifyResponse(line);
    (void)describeResponse(response);
    if (const auto report = parseStatusReport(line)) {
      (void)toString(report->state);
      if (!report->work_offset.empty()) offset = report->work_offset;
      (void)machinePosition(*report, offset);
      (void)workPosition(*report, offset);
    }
  }
  (void)parseBuildInfo(lines);
  (void)workOffsetOf(parseParameters(lines));
  (void)parseSettings(lines);
  (void)plannedLineTimes(lines);
  // Unsplit text too: the parsers promise any input, newlines included.
  (void)classifyResponse(bytes);
  (void)parseStatusReport(bytes);
  (void)parseBuildInfo({std::string(bytes)});
  return 0;
}
