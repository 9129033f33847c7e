// The gesture readers on small files in the real layouts (tests/data/gesture) and on broken
// variants written here: every error must name the file and the line at fault.
#include "gesture/gesture.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include "gesture/failure.hpp"

namespace shufa::gesture {
namespace {

std::string dataPath(const std::string& file) {
  return std::string(SHUFA_SOURCE_DIR) + "/tests/data/gesture/" + file;
}

std::ifstream openData(const std::string& file) {
  std::ifstream in(dataPath(file));
  EXPECT_TRUE(in.good()) << dataPath(file);
  return in;
}

std::string joinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& line : lines) text += line + "\n";
  return text;
}

void expectPoint(const cv::Point3d& actual, const cv::Point3d& expected) {
  EXPECT_NEAR(actual.x, expected.x, 1e-9);
  EXPECT_NEAR(actual.y, expected.y, 1e-9);
  EXPECT_NEAR(actual.z, expected.z, 1e-9);
}

// ---- MSRC-12

/// One MSRC-12 line: time, then 20 joints x (x y z w); the right arm at joints 8-11, every
/// other joint at (0, 0.5, 2.5).
std::string msrcLine(const std::string& time, double hand_x) {
  std::ostringstream line;
  line << time;
  for (int j = 0; j < 20; ++j) {
    if (j == 8)
      line << " 0.2 0.4 2 1";
    else if (j == 9)
      line << " 0.25 0.4 1.7 1";
    else if (j == 10)
      line << " 0.3 0.4 1.45 1";
    else if (j == 11)
      line << " " << hand_x << " 0.4 1.38 1";
    else
      line << " 0 0.5 2.5 1";
  }
  return line.str();
}

std::vector<std::string> msrcLines(int frames) {
  std::vector<std::string> lines;
  for (int i = 0; i < frames; ++i) {
    std::ostringstream time;
    time << i / 30.0;
    lines.push_back(msrcLine(time.str(), 0.31 + 0.01 * i));
  }
  return lines;
}

ArmTrack readMsrcText(const std::string& text) {
  std::istringstream in(text);
  return readMsrc12(in, "bad.csv");
}

TEST(GestureMsrc12, ReadsRightArmColumnsOfCommittedFile) {
  auto in = openData("msrc12_right_arm.csv");
  const ArmTrack track = readMsrc12(in, "msrc12_right_arm.csv");
  EXPECT_EQ(track.source, "msrc12");
  ASSERT_EQ(track.frames.size(), 6u);
  // The file puts joints 8-11 at these values (other joints carry j/100, -j/100, 2.5).
  expectPoint(track.frames[0].shoulder, {0.20, 0.40, 2.00});
  expectPoint(track.frames[0].elbow, {0.25, 0.40, 1.70});
  expectPoint(track.frames[0].wrist, {0.30, 0.40, 1.45});
  expectPoint(track.frames[0].hand, {0.31, 0.40, 1.38});
  expectPoint(track.frames[5].hand, {0.36, 0.40, 1.38});
  EXPECT_NEAR(track.frames[5].time_s, 0.1667, 1e-9);  // written with 4 decimals, seconds
}

TEST(GestureMsrc12, MillisecondTimesBecomeSeconds) {
  // Steps of ~33 per frame are milliseconds at 30 Hz.
  const std::string text = joinLines(
      {msrcLine("0", 0.3), msrcLine("33", 0.31), msrcLine("67", 0.32), msrcLine("100", 0.33)});
  const ArmTrack track = readMsrcText(text);
  ASSERT_EQ(track.frames.size(), 4u);
  EXPECT_NEAR(track.frames[3].time_s, 0.1, 1e-12);
  EXPECT_NEAR(track.frames[1].time_s, 0.033, 1e-12);
}

TEST(GestureMsrc12, BlankLinesAndCrlfKeepLineNumbers) {
  auto lines = msrcLines(4);
  lines[1] += "\r";
  lines.insert(lines.begin(), "");  // line 1 blank: the frames are lines 2-5
  lines[3] = lines[3].substr(0, lines[3].rfind(' '));
  EXPECT_TRUE(failsAt([&] { readMsrcText(joinLines(lines)); }, "bad.csv:4", "expected 81 columns"));
  lines = msrcLines(4);
  lines[1] += "\r";
  EXPECT_EQ(readMsrcText(joinLines(lines)).frames.size(), 4u);
}

TEST(GestureMsrc12, BrokenFilesNameFileAndLine) {
  auto broken = [](int line, const std::string& replacement) {
    auto lines = msrcLines(6);
    lines[line - 1] = replacement;
    return joinLines(lines);
  };
  const std::string full = msrcLine("0.1", 0.3);
  const std::string short_row = full.substr(0, full.rfind(' '));  // 80 columns
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(3, short_row)); }, "bad.csv:3",
                      "expected 81 columns (time + 20 joints x 4), found 80"));
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(3, full + " 1")); }, "bad.csv:3", "found 82"));
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(2, msrcLine("0.05", NAN))); }, "bad.csv:2",
                      "column 45 is not finite"));
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(2, msrcLine("inf", 0.3))); }, "bad.csv:2",
                      "column 0 is not finite"));
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(2, msrcLine("0.05", 0.3) + "x")); }, "bad.csv:2",
                      "column 80 is not a number ('1x')"));
  // Millimetres in a file that must be metres: the hand at x = 312.
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(4, msrcLine("0.1", 312))); }, "bad.csv:4",
                      "column 45 is 312: Kinect coordinates are metres"));
  // Frame 5 repeats frame 4's time (4/30 s).
  std::ostringstream repeat;
  repeat << 3 / 30.0;
  EXPECT_TRUE(failsAt([&] { readMsrcText(broken(5, msrcLine(repeat.str(), 0.3))); }, "bad.csv:5",
                      "does not increase"));
  EXPECT_TRUE(failsAt([&] { readMsrcText(""); }, "bad.csv:1", "empty file"));
  EXPECT_TRUE(failsAt([&] { readMsrcText("\n\n"); }, "bad.csv:1", "empty file"));
  EXPECT_TRUE(
      failsAt([&] { readMsrcText(msrcLine("0", 0.3) + "\n"); }, "bad.csv:2", "too few frames: 1"));
  // Two frames a second apart are neither seconds nor milliseconds at Kinect rates.
  EXPECT_TRUE(failsAt(
      [&] {
        readMsrcText(joinLines({msrcLine("0", 0.3), msrcLine("1", 0.31)}));
      },
      "bad.csv:2", "neither seconds nor milliseconds"));
  // A file cut in the middle of a line.
  const std::string text = joinLines(msrcLines(6));
  EXPECT_TRUE(failsAt([&] { readMsrcText(text.substr(0, text.size() - 40)); }, "bad.csv:6",
                      "expected 81 columns"));
}

// ---- NTU RGB+D

TEST(GestureNtu, ReadsFirstTrackedBodyAndSkipsEmptyFrames) {
  auto in = openData("ntu_right_arm.skeleton");
  const ArmTrack track = readNtuSkeleton(in, "ntu_right_arm.skeleton");
  EXPECT_EQ(track.source, "ntu");
  // Frame 2 of 3 has no body: a gap. Frame 3's first body is not tracked (state 1), its second
  // is (state 2) and has the shoulder at x = 0.12.
  ASSERT_EQ(track.frames.size(), 2u);
  EXPECT_NEAR(track.frames[0].time_s, 0.0, 1e-12);
  EXPECT_NEAR(track.frames[1].time_s, 2.0 / 30, 1e-12);
  expectPoint(track.frames[0].shoulder, {0.10, 0.30, 3.0});
  expectPoint(track.frames[0].elbow, {0.35, 0.30, 2.9});
  expectPoint(track.frames[0].wrist, {0.60, 0.30, 2.8});
  expectPoint(track.frames[0].hand, {0.68, 0.31, 2.78});
  expectPoint(track.frames[1].shoulder, {0.12, 0.30, 3.0});
  expectPoint(track.frames[1].hand, {0.70, 0.31, 2.78});
}

/// An NTU file of `frames` frames with one body each; the right hand moves 1 cm a frame.
std::vector<std::string> ntuLines(int frames) {
  std::vector<std::string> lines = {std::to_string(frames)};
  for (int f = 0; f < frames; ++f) {
    lines.push_back("1");
    lines.push_back("72057594037931101 0 1 1 1 1 0 0.01 -0.02 2");
    lines.push_back("25");
    for (int j = 0; j < 25; ++j) {
      std::ostringstream joint;
      joint << (j == 11 ? 0.6 + 0.01 * f : 0.1 * (j % 5)) << " 0.3 3 260.5 190.2 900.1 510.7 "
            << "0.9 0 0.1 0 2";
      lines.push_back(joint.str());
    }
  }
  return lines;
}

ArmTrack readNtuText(const std::string& text) {
  std::istringstream in(text);
  return readNtuSkeleton(in, "bad.skeleton");
}

TEST(GestureNtu, ReadsGeneratedFile) {
  const ArmTrack track = readNtuText(joinLines(ntuLines(4)));
  ASSERT_EQ(track.frames.size(), 4u);
  EXPECT_NEAR(track.frames[3].time_s, 0.1, 1e-12);
  EXPECT_NEAR(track.frames[3].hand.x, 0.63, 1e-12);
}

TEST(GestureNtu, PrefersTheFirstTrackedOfSeveralBodies) {
  // Two frames, each with three bodies: tracked (state 2, shoulder x 0.3),
  // not tracked (state 1), tracked again. The first tracked body is body 0.
  std::vector<std::string> lines = {"2"};
  for (int f = 0; f < 2; ++f) {
    lines.push_back("3");
    for (const auto& [state, x] : {std::pair{2, 0.3}, std::pair{1, -1.0}, std::pair{2, 1.5}}) {
      lines.push_back("72057594037931101 0 1 1 1 1 0 0.01 -0.02 " + std::to_string(state));
      lines.push_back("25");
      for (int j = 0; j < 25; ++j) {
        std::ostringstream joint;
        joint << x << " 0.3 3 260.5 190.2 900.1 510.7 0.9 0 0.1 0 2";
        lines.push_back(joint.str());
      }
    }
  }
  const ArmTrack track = readNtuText(joinLines(lines));
  ASSERT_EQ(track.frames.size(), 2u);
  EXPECT_DOUBLE_EQ(track.frames[0].shoulder.x, 0.3);
  EXPECT_DOUBLE_EQ(track.frames[1].hand.x, 0.3);
}

TEST(GestureNtu, UntrackedArmJointIsAGap) {
  auto lines = ntuLines(4);
  // Frame 2 (0-based 1) starts at line 30; its joint 10 (right wrist) is line 30 + 3 + 10.
  lines[30 + 3 + 10 - 1].back() = '0';
  const ArmTrack track = readNtuText(joinLines(lines));
  ASSERT_EQ(track.frames.size(), 3u);
  EXPECT_NEAR(track.frames[1].time_s, 2.0 / 30, 1e-12);
}

TEST(GestureNtu, BrokenFilesNameFileAndLine) {
  // Layout: line 1 frame count; frame f (0-based) at line 2 + 28 f: body count, body info,
  // joint count, then 25 joint lines.
  auto broken = [](int line, const std::string& replacement) {
    auto lines = ntuLines(3);
    lines[line - 1] = replacement;
    return joinLines(lines);
  };
  EXPECT_TRUE(failsAt([&] { readNtuText(broken(32, "24")); }, "bad.skeleton:32",
                      "expected 25 joints, found 24"));
  EXPECT_TRUE(failsAt([&] { readNtuText(broken(40, "0.1 0.3 3 260 190 900 510 0.9 0 0.1 0")); },
                      "bad.skeleton:40", "expected 12 columns (joint), found 11"));
  EXPECT_TRUE(failsAt([&] { readNtuText(broken(40, "nan 0.3 3 260 190 900 510 0.9 0 0.1 0 2")); },
                      "bad.skeleton:40", "column 0 is not finite"));
  EXPECT_TRUE(
      failsAt([&] { readNtuText(broken(40, "218.1 301 3000 260 190 900 510 0.9 0 0 0 2")); },
              "bad.skeleton:40", "coordinate 0 is 218.1: Kinect coordinates are metres"));
  EXPECT_TRUE(failsAt([&] { readNtuText(broken(31, "72057594037931101 0 1 1 1 1 0 0.01 2")); },
                      "bad.skeleton:31", "expected 10 columns (body info), found 9"));
  EXPECT_TRUE(failsAt([&] { readNtuText(broken(1, "three")); }, "bad.skeleton:1",
                      "frame count is not a non-negative integer ('three')"));
  EXPECT_TRUE(failsAt([&] { readNtuText(broken(58, "1 2")); }, "bad.skeleton:58",
                      "expected one number (body count)"));
  // The header announces 4 frames, the file holds 3: it ends where frame 4 should start.
  auto lines = ntuLines(3);
  lines[0] = "4";
  EXPECT_TRUE(failsAt([&] { readNtuText(joinLines(lines)); }, "bad.skeleton:86",
                      "file ends early: expected the body count of frame 4 of 4"));
  // Cut inside frame 3's joints (lines 61-85): 70 lines kept, line 71 (joint 10) is missing.
  lines = ntuLines(3);
  lines.resize(70);
  EXPECT_TRUE(failsAt([&] { readNtuText(joinLines(lines)); }, "bad.skeleton:71",
                      "file ends early: expected joint 10 of body 0 of frame 3 of 3"));
  lines = ntuLines(3);
  lines.push_back("1");
  EXPECT_TRUE(failsAt([&] { readNtuText(joinLines(lines)); }, "bad.skeleton:86",
                      "data after the 3 frames announced"));
  EXPECT_TRUE(failsAt([&] { readNtuText(""); }, "bad.skeleton:1", "empty file"));
  EXPECT_TRUE(failsAt([&] { readNtuText(joinLines(ntuLines(1))); }, "bad.skeleton:30",
                      "too few frames: 1"));
  EXPECT_TRUE(failsAt([&] { readNtuText("2\n0\n0\n"); }, "bad.skeleton:4", "too few frames: 0"));
}

// ---- CSV and JSON point lists

TEST(GesturePointsCsv, ReadsCommittedFile) {
  auto in = openData("points.csv");
  const Trajectory trajectory = readPointsCsv(in, "points.csv");
  EXPECT_EQ(trajectory.source, "csv");
  EXPECT_EQ(trajectory.units, "mm");
  EXPECT_FALSE(trajectory.y_down);
  ASSERT_EQ(trajectory.samples.size(), 3u);
  EXPECT_DOUBLE_EQ(trajectory.samples[2].time_s, 0.02);
  EXPECT_DOUBLE_EQ(trajectory.samples[2].x, 12.5);
  EXPECT_DOUBLE_EQ(trajectory.samples[2].y, 21.0);
  ASSERT_TRUE(trajectory.samples[1].pressure.has_value());
  EXPECT_DOUBLE_EQ(*trajectory.samples[1].pressure, 0.6);
  EXPECT_FALSE(trajectory.samples[0].z.has_value());
  EXPECT_FALSE(trajectory.samples[0].tilt_x_deg.has_value());
}

Trajectory readCsvText(const std::string& text) {
  std::istringstream in(text);
  return readPointsCsv(in, "bad.csv");
}

TEST(GesturePointsCsv, ColumnsInAnyOrderAndScreenDefaults) {
  const Trajectory trajectory =
      readCsvText("y, X ,t,tilt_x,tilt_y,z\n5,1,0,10,-20,0.5\n6,2,0.1,11,-21,0.6\n");
  EXPECT_EQ(trajectory.units, "px");
  EXPECT_TRUE(trajectory.y_down);
  ASSERT_EQ(trajectory.samples.size(), 2u);
  EXPECT_DOUBLE_EQ(trajectory.samples[1].x, 2);
  EXPECT_DOUBLE_EQ(trajectory.samples[1].y, 6);
  EXPECT_DOUBLE_EQ(*trajectory.samples[1].z, 0.6);
  EXPECT_DOUBLE_EQ(*trajectory.samples[1].tilt_x_deg, 11);
  EXPECT_DOUBLE_EQ(*trajectory.samples[1].tilt_y_deg, -21);
}

TEST(GesturePointsCsv, BrokenFilesNameFileAndLine) {
  EXPECT_TRUE(failsAt([] { readCsvText("t,x\n0,1\n"); }, "bad.csv:1", "missing column 'y'"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y,speed\n"); }, "bad.csv:1", "unknown column"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y,x\n"); }, "bad.csv:1", "appears twice"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y\n0,1,2\n0.1,1\n"); }, "bad.csv:3",
                      "expected 3 columns, found 2"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y\n0,1,2\n0.1,nan,2\n"); }, "bad.csv:3",
                      "column 1 is not finite"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y\n0,1,2\n0.1,1,2\n0.1,1,3\n"); }, "bad.csv:4",
                      "does not increase"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y,pressure\n0,1,2,0.5\n0.1,1,2,1.5\n"); }, "bad.csv:3",
                      "pressure outside 0..1"));
  EXPECT_TRUE(
      failsAt([] { readCsvText("# units: inch\nt,x,y\n"); }, "bad.csv:1", "unknown units 'inch'"));
  EXPECT_TRUE(failsAt([] { readCsvText("t,x,y\n0,1,2\n"); }, "bad.csv:3", "too few samples: 1"));
  EXPECT_TRUE(failsAt([] { readCsvText(""); }, "bad.csv:1", "empty file"));
}

TEST(GesturePointsJson, ReadsCommittedFile) {
  auto in = openData("points.json");
  const Trajectory trajectory = readPointsJson(in, "points.json");
  EXPECT_EQ(trajectory.source, "json");
  EXPECT_EQ(trajectory.units, "cm");
  EXPECT_FALSE(trajectory.y_down);
  ASSERT_EQ(trajectory.samples.size(), 3u);
  EXPECT_DOUBLE_EQ(trajectory.samples[1].x, 1.5);
  EXPECT_DOUBLE_EQ(*trajectory.samples[1].z, 0.2);
  EXPECT_DOUBLE_EQ(*trajectory.samples[2].pressure, 0.4);
  EXPECT_DOUBLE_EQ(*trajectory.samples[2].tilt_x_deg, 10);
  EXPECT_DOUBLE_EQ(*trajectory.samples[2].tilt_y_deg, -5);
  EXPECT_FALSE(trajectory.samples[0].pressure.has_value());
}

Trajectory readJsonText(const std::string& text) {
  std::istringstream in(text);
  return readPointsJson(in, "bad.json");
}

TEST(GesturePointsJson, BareArrayIsScreenPixels) {
  const Trajectory trajectory =
      readJsonText(R"([{"t": 0, "x": 1, "y": 2}, {"t": 0.5, "x": 3, "y": 4}])");
  EXPECT_EQ(trajectory.units, "px");
  EXPECT_TRUE(trajectory.y_down);
  ASSERT_EQ(trajectory.samples.size(), 2u);
  EXPECT_DOUBLE_EQ(trajectory.samples[1].y, 4);
}

TEST(GesturePointsJson, BrokenFilesNameFileAndLine) {
  const std::string head = "{\n  \"units\": \"px\",\n  \"points\": [\n";
  // Lines 4, 5, 6 hold points 0, 1, 2.
  EXPECT_TRUE(failsAt(
      [&] {
        readJsonText(head + R"(    {"t": 0, "x": 1, "y": 2},
    {"t": 1, "x": 1 "y": 2},
    {"t": 2, "x": 1, "y": 2}]})");
      },
      "bad.json:5", "invalid JSON"));
  EXPECT_TRUE(failsAt(
      [&] {
        readJsonText(head + R"(    {"t": 0, "x": 1, "y": 2},
    {"t": 1, "x": 1, "y": 2},
    {"t": 2, "y": 2}]})");
      },
      "bad.json:6", "point 2: missing \"x\""));
  EXPECT_TRUE(failsAt(
      [&] {
        readJsonText(head + R"(    {"t": 0, "x": 1, "y": 2},
    {"t": 0, "x": 1, "y": 3},
    {"t": 2, "x": 1, "y": 2}]})");
      },
      "bad.json:5", "point 1: time 0 s does not increase"));
  EXPECT_TRUE(failsAt(
      [&] {
        readJsonText(head + R"(    {"t": 0, "x": 1, "y": 2},
    {"t": 1, "x": "1", "y": 3}]})");
      },
      "bad.json:5", "\"x\" is not a number"));
  EXPECT_TRUE(failsAt([&] { readJsonText("{\n\"units\": \"inch\",\n\"points\": []}"); },
                      "bad.json:2", "\"units\" must be one of"));
  EXPECT_TRUE(failsAt([&] { readJsonText(head + "    {\"t\": 0, \"x\": 1, \"y\": 2}\n  ]\n}"); },
                      "bad.json:3", "too few samples: 1"));
  EXPECT_TRUE(failsAt([&] { readJsonText(head + "    {\"t\": 0, \"x\": 1,"); }, "bad.json:4",
                      "invalid JSON"));
  EXPECT_TRUE(failsAt([&] { readJsonText(" \n"); }, "bad.json:1", "empty file"));
  EXPECT_TRUE(failsAt([&] { readJsonText("{\"dots\": []}"); }, "bad.json:1",
                      "expected an array \"points\""));
}

// ---- Pointer Events

TEST(GesturePointer, KeepsDownToUpWithPressureTiltAndType) {
  auto in = openData("pen_stroke.json");
  const Trajectory trajectory = readPointerEvents(in, "pen_stroke.json");
  EXPECT_EQ(trajectory.source, "pointer");
  EXPECT_EQ(trajectory.pointer_type, "pen");
  EXPECT_EQ(trajectory.units, "px");
  EXPECT_TRUE(trajectory.y_down);
  // Events: hover move (before down), down, a touch pointer's move (other pointerId), two pen
  // moves, up, a move after up. Kept: down, the two pen moves, up.
  ASSERT_EQ(trajectory.samples.size(), 4u);
  const double xs[] = {100, 110, 125, 130};
  const double times[] = {1.0165, 1.033, 1.0495, 1.066};  // ms in the file
  const double pressures[] = {0.35, 0.6, 0.8, 0};
  const double tilt_x[] = {20, 22, 25, 25};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(trajectory.samples[i].x, xs[i]);
    EXPECT_NEAR(trajectory.samples[i].time_s, times[i], 1e-12);
    EXPECT_DOUBLE_EQ(*trajectory.samples[i].pressure, pressures[i]);
    EXPECT_DOUBLE_EQ(*trajectory.samples[i].tilt_x_deg, tilt_x[i]);
  }
  EXPECT_DOUBLE_EQ(trajectory.samples[0].y, 200);
  EXPECT_DOUBLE_EQ(*trajectory.samples[0].tilt_y_deg, -10);
}

Trajectory readPointerText(const std::string& text) {
  std::istringstream in(text);
  return readPointerEvents(in, "bad.json");
}

std::string event(const std::string& type, double t, double x, const std::string& extra = "") {
  std::ostringstream out;
  out << "  {\"type\": \"" << type << "\", \"pointerType\": \"mouse\", \"t\": " << t
      << ", \"x\": " << x << ", \"y\": 5" << extra << "}";
  return out.str();
}

TEST(GesturePointer, MouseWithoutPressure) {
  const Trajectory trajectory = readPointerText("{\"events\": [\n" + event("pointerdown", 0, 1) +
                                                ",\n" + event("pointerup", 20, 2) + "]}");
  EXPECT_EQ(trajectory.pointer_type, "mouse");
  ASSERT_EQ(trajectory.samples.size(), 2u);
  EXPECT_FALSE(trajectory.samples[0].pressure.has_value());
  EXPECT_DOUBLE_EQ(trajectory.samples[1].time_s, 0.02);
}

TEST(GesturePointer, BrokenRecordingsNameFileAndLine) {
  const std::string open = "{\"events\": [\n";  // events from line 2 on
  EXPECT_TRUE(failsAt(
      [&] {
        readPointerText(open + event("pointerdown", 0, 1) + ",\n" + event("pointermove", 10, 2) +
                        "]}");
      },
      "bad.json:3", "no pointerup after the pointerdown"));
  EXPECT_TRUE(failsAt(
      [&] {
        readPointerText(open + event("pointerdown", 0, 1) + ",\n" + event("pointercancel", 10, 2) +
                        "]}");
      },
      "bad.json:3", "pointercancel before pointerup"));
  EXPECT_TRUE(failsAt(
      [&] {
        readPointerText(open + event("pointerdown", 0, 1) + ",\n" +
                        event("pointermove", 10, 2, ", \"pressure\": 2") + ",\n" +
                        event("pointerup", 20, 3) + "]}");
      },
      "bad.json:3", "event 1: pressure outside 0..1"));
  EXPECT_TRUE(failsAt(
      [&] {
        readPointerText(open + event("pointerdown", 10, 1) + ",\n" + event("pointermove", 10, 2) +
                        ",\n" + event("pointerup", 20, 3) + "]}");
      },
      "bad.json:3", "does not increase"));
  EXPECT_TRUE(failsAt([&] { readPointerText(open + event("pointermove", 0, 1) + "]}"); },
                      "bad.json:2", "no pointerdown event"));
  EXPECT_TRUE(failsAt(
      [&] {
        readPointerText(open +
                        "  {\"type\": \"pointerdown\", \"pointerType\": \"stylus\", "
                        "\"t\": 0, \"x\": 1, \"y\": 1}]}");
      },
      "bad.json:2", "unknown pointerType 'stylus'"));
  // Cut after a comma: the parser ran out at the end of line 2.
  EXPECT_TRUE(failsAt([&] { readPointerText(open + event("pointerdown", 0, 1) + ",\n"); },
                      "bad.json:2", "invalid JSON"));
}

// ---- importFile

/// A file under a fresh temporary folder, named for the running test.
std::string writeTemp(const std::string& file, const std::string& text) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const auto dir = std::filesystem::temp_directory_path() /
                   (std::string("shufa_gesture_") + info->test_suite_name() + "_" + info->name());
  std::filesystem::create_directories(dir);
  const auto path = (dir / file).string();
  std::ofstream(path) << text;
  return path;
}

TEST(GestureImport, DispatchesByExtensionAndContent) {
  EXPECT_EQ(importFile(dataPath("points.csv")).source, "csv");
  EXPECT_EQ(importFile(dataPath("points.json")).source, "json");
  const Trajectory pointer = importFile(dataPath("pen_stroke.json"));
  EXPECT_EQ(pointer.source, "pointer");
  EXPECT_EQ(pointer.samples.size(), 4u);
}

TEST(GestureImport, SkeletonFilesGoThroughWritingMotion) {
  // MSRC-12: still for 10 frames, the hand 1 cm a frame to the right for frames 10-30, still
  // to frame 40; arm straight (shoulder, elbow, wrist on one line).
  std::vector<std::string> lines;
  for (int i = 0; i <= 40; ++i) {
    std::ostringstream time;
    time << i / 30.0;
    const double hand_x = 0.31 + 0.01 * std::clamp(i - 10, 0, 20);
    lines.push_back(msrcLine(time.str(), hand_x));
  }
  const Trajectory msrc = importFile(writeTemp("stroke.csv", joinLines(lines)));
  EXPECT_EQ(msrc.source, "msrc12");
  EXPECT_EQ(msrc.units, "m");
  EXPECT_FALSE(msrc.y_down);
  ASSERT_FALSE(msrc.samples.empty());
  EXPECT_NEAR(msrc.samples.front().time_s, 10 / 30.0, 2.5 / 30);
  EXPECT_NEAR(msrc.samples.back().time_s, 30 / 30.0, 2.5 / 30);
  EXPECT_NEAR(msrc.samples.back().x - msrc.samples.front().x, 0.2, 0.025);

  // right_arm.bvh has 3 frames, all moving (see bvh_test.cpp for the positions): with
  // min_frames 3 the motion is all of them; the hand is the End Site, in metres.
  GestureParams params;
  params.min_frames = 3;
  const Trajectory bvh = importFile(dataPath("right_arm.bvh"), params);
  EXPECT_EQ(bvh.source, "bvh");
  ASSERT_EQ(bvh.samples.size(), 3u);
  EXPECT_NEAR(bvh.samples[0].x, -0.78, 1e-9);
  EXPECT_NEAR(bvh.samples[2].y, 2.01, 1e-9);
  // With the default 5 frames the file is too short.
  EXPECT_TRUE(failsAt([] { importFile(dataPath("right_arm.bvh")); }, dataPath("right_arm.bvh"),
                      "too few frames: 3"));
  // The NTU file has 2 usable frames.
  EXPECT_TRUE(failsAt([] { importFile(dataPath("ntu_right_arm.skeleton")); },
                      dataPath("ntu_right_arm.skeleton"), "too few frames: 2"));
}

TEST(GestureImport, BadPathsAndExtensions) {
  EXPECT_TRUE(failsAt([] { importFile("/nowhere/stroke.txt"); }, "/nowhere/stroke.txt",
                      "unknown extension '.txt'"));
  EXPECT_TRUE(
      failsAt([] { importFile("/nowhere/stroke"); }, "/nowhere/stroke", "unknown extension ''"));
  EXPECT_TRUE(failsAt([] { importFile("/nowhere/stroke.csv"); }, "/nowhere/stroke.csv",
                      "cannot open file"));
  const std::string empty = writeTemp("empty.csv", "");
  EXPECT_TRUE(failsAt([&] { importFile(empty); }, empty + ":1", "empty file"));
  const std::string upper = writeTemp("STROKE.JSON", "[{\"t\": 0, \"x\": 1, \"y\": 2},\n{]");
  EXPECT_TRUE(failsAt([&] { importFile(upper); }, upper + ":2", "invalid JSON"));
}

}  // namespace
}  // namespace shufa::gesture
