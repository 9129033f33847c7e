// Every gesture file reader on the same bytes (importFile picks one by extension and
// content; here each gets every input), then what the import does with what they read:
// the writing motion of a skeleton, the planar path and the 15-point stroke.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <sstream>
#include <string>

#include "gesture/gesture.hpp"

using namespace shufa::gesture;

namespace {

void strokeOf(const Trajectory& trajectory) {
  const auto path = planarPath(trajectory);
  if (path.size() < 2) return;
  const StrokeSamples samples = sampleStroke(path);
  if (samples.points.size() < 2) return;
  const auto scaled =
      scaledStroke(samples, samples.points.front(), samples.points.back() + cv::Point2d(3, 4));
  (void)strokePoints(scaled);
}

void readAndUse(const std::string& text, const std::function<ArmTrack(std::istream&)>& read) {
  try {
    std::istringstream in(text);
    const ArmTrack track = read(in);
    for (const auto& frame : track.frames) (void)elbowAngleDeg(frame);
    strokeOf(writingMotion(track, GestureParams{}, "fuzz"));
  } catch (const GestureError&) {
  }
}

void readAndUse(const std::string& text, const std::function<Trajectory(std::istream&)>& read) {
  try {
    std::istringstream in(text);
    strokeOf(read(in));
  } catch (const GestureError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Recordings are read whole; a bound keeps each run fast (the readers are linear).
  if (size > 64 * 1024) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  readAndUse(text, [](std::istream& in) { return readMsrc12(in, "fuzz.csv"); });
  readAndUse(text, [](std::istream& in) { return readNtuSkeleton(in, "fuzz.skeleton"); });
  readAndUse(text, [](std::istream& in) { return readBvh(in, "fuzz.bvh"); });
  readAndUse(text, [](std::istream& in) { return readPointsCsv(in, "fuzz.csv"); });
  readAndUse(text, [](std::istream& in) { return readPointsJson(in, "fuzz.json"); });
  readAndUse(text, [](std::istream& in) { return readPointerEvents(in, "fuzz.json"); });
  return 0;
}
