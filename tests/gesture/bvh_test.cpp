// BVH: forward kinematics against positions worked out by hand, the right arm found by name,
// and broken files named with their line.
#include "gesture/gesture.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <sstream>
#include "gesture/failure.hpp"

namespace shufa::gesture {
namespace {

void expectPoint(const cv::Point3d& actual, const cv::Point3d& expected) {
  EXPECT_NEAR(actual.x, expected.x, 1e-9);
  EXPECT_NEAR(actual.y, expected.y, 1e-9);
  EXPECT_NEAR(actual.z, expected.z, 1e-9);
}

std::string joinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& line : lines) text += line + "\n";
  return text;
}

ArmTrack readBvhText(const std::string& text, double units_per_metre = 100) {
  std::istringstream in(text);
  return readBvh(in, "bad.bvh", units_per_metre);
}

// A two-joint chain (shoulder and elbow rotate; the hand's own rotation stays 0), one line per
// entry so that the tests below can name line numbers: MOTION is line 21, frames 24-26.
std::vector<std::string> chainLines() {
  return {
      "HIERARCHY",                                                                 // 1
      "ROOT RightArm",                                                             // 2
      "{",                                                                         // 3
      "  OFFSET 1 0 0",                                                            // 4
      "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",  // 5
      "  JOINT RightForeArm",                                                      // 6
      "  {",                                                                       // 7
      "    OFFSET 30 0 0",                                                         // 8
      "    CHANNELS 3 Zrotation Yrotation Xrotation",                              // 9
      "    JOINT RightHand",                                                       // 10
      "    {",                                                                     // 11
      "      OFFSET 25 0 0",                                                       // 12
      "      CHANNELS 3 Zrotation Yrotation Xrotation",                            // 13
      "      End Site",                                                            // 14
      "      {",                                                                   // 15
      "        OFFSET 5 0 0",                                                      // 16
      "      }",                                                                   // 17
      "    }",                                                                     // 18
      "  }",                                                                       // 19
      "}",                                                                         // 20
      "MOTION",                                                                    // 21
      "Frames: 3",                                                                 // 22
      "Frame Time: 0.04",                                                          // 23
      "0 0 0 0 0 0 0 0 0 0 0 0",                                                   // 24
      "0 0 0 90 0 0 -90 0 0 0 0 0",                                                // 25
      "10 20 30 90 0 90 90 0 0 0 0 0",                                             // 26
  };
}

TEST(GestureBvh, ForwardKinematicsOfTwoJointChain) {
  // Rz(90) turns (x, y, z) into (-y, x, z); Rx(90) turns it into (x, -z, y). Units 1 per metre
  // keeps the file's numbers.
  const ArmTrack track = readBvhText(joinLines(chainLines()), 1);
  EXPECT_EQ(track.source, "bvh");
  ASSERT_EQ(track.frames.size(), 3u);
  EXPECT_NEAR(track.frames[2].time_s, 0.08, 1e-12);

  // Frame 0, no rotation: the offsets add up along x from the root offset (1, 0, 0).
  expectPoint(track.frames[0].shoulder, {1, 0, 0});
  expectPoint(track.frames[0].elbow, {31, 0, 0});
  expectPoint(track.frames[0].wrist, {56, 0, 0});
  expectPoint(track.frames[0].hand, {61, 0, 0});  // the End Site, 5 beyond the hand joint

  // Frame 1: shoulder Rz(90) turns the upper arm (30, 0, 0) into (0, 30, 0); the elbow's
  // Rz(-90) undoes it for the forearm, which points along +x again: a right angle.
  expectPoint(track.frames[1].shoulder, {1, 0, 0});
  expectPoint(track.frames[1].elbow, {1, 30, 0});
  expectPoint(track.frames[1].wrist, {26, 30, 0});
  expectPoint(track.frames[1].hand, {31, 30, 0});
  EXPECT_NEAR(elbowAngleDeg(track.frames[1]), 90, 1e-9);

  // Frame 2: root at (1 + 10, 20, 30); shoulder rotation Rz(90) * Ry(0) * Rx(90) in the
  // declared order. Upper arm: Rx(90) (30,0,0) = (30,0,0), then Rz(90) -> (0,30,0). Forearm
  // with the elbow's Rz(90): Rz(90) (25,0,0) = (0,25,0); Rx(90) -> (0,0,25); Rz(90) ->
  // (0,0,25). The End Site likewise (0,0,5). (Applied the other way round, Rx(90) Rz(90),
  // the elbow would land at (11, 20, 60).)
  expectPoint(track.frames[2].shoulder, {11, 20, 30});
  expectPoint(track.frames[2].elbow, {11, 50, 30});
  expectPoint(track.frames[2].wrist, {11, 50, 55});
  expectPoint(track.frames[2].hand, {11, 50, 60});
}

TEST(GestureBvh, ConvertsToMetres) {
  const ArmTrack track = readBvhText(joinLines(chainLines()));  // 100 units a metre
  expectPoint(track.frames[2].elbow, {0.11, 0.50, 0.30});
  expectPoint(track.frames[2].hand, {0.11, 0.50, 0.60});
  EXPECT_THROW(readBvhText(joinLines(chainLines()), 0), std::invalid_argument);
}

TEST(GestureBvh, CommittedFilePrefersRightArmOverRightShoulder) {
  std::ifstream in(std::string(SHUFA_SOURCE_DIR) + "/tests/data/gesture/right_arm.bvh");
  ASSERT_TRUE(in.good());
  const ArmTrack track = readBvh(in, "right_arm.bvh");
  ASSERT_EQ(track.frames.size(), 3u);
  // Hips at (0, 90, 0); Spine +40 y; RightShoulder (collarbone) (-5, +10); RightArm -12 x;
  // RightForeArm -28 x; RightHand -25 x; End Site -8 x. A LeftArm branch is ignored.
  expectPoint(track.frames[0].shoulder, {-0.17, 1.40, 0});
  expectPoint(track.frames[0].elbow, {-0.45, 1.40, 0});
  expectPoint(track.frames[0].wrist, {-0.70, 1.40, 0});
  expectPoint(track.frames[0].hand, {-0.78, 1.40, 0});
  // Frame 1 moves the hips 10 to the right.
  expectPoint(track.frames[1].hand, {-0.68, 1.40, 0});
  // Frame 2 turns RightArm by Rz(-90), (x, y, z) -> (y, -x, z): the arm (-28, 0, 0) points up.
  expectPoint(track.frames[2].shoulder, {-0.07, 1.40, 0});
  expectPoint(track.frames[2].elbow, {-0.07, 1.68, 0});
  expectPoint(track.frames[2].wrist, {-0.07, 1.93, 0});
  expectPoint(track.frames[2].hand, {-0.07, 2.01, 0});
  EXPECT_NEAR(track.frames[2].time_s, 0.066666, 1e-12);
}

/// A rig with other names: a namespace prefix, other case, RightShoulder/RightElbow/RightWrist,
/// and the hand's tip given by `fingers` (child joint lines) instead of an End Site.
std::string otherRig(const std::vector<std::string>& fingers) {
  std::vector<std::string> lines = {"HIERARCHY",
                                    "ROOT Body{",
                                    "OFFSET 0 0 0",
                                    "CHANNELS 3 Xposition Yposition Zposition",
                                    "JOINT mixamorig:RIGHTSHOULDER",
                                    "{",
                                    "OFFSET 0 100 0",
                                    "CHANNELS 3 Zrotation Xrotation Yrotation",
                                    "JOINT RightElbow",
                                    "{",
                                    "OFFSET -30 0 0",
                                    "CHANNELS 3 Zrotation Xrotation Yrotation",
                                    "JOINT rightwrist",
                                    "{",
                                    "OFFSET -25 0 0",
                                    "CHANNELS 3 Zrotation Xrotation Yrotation"};
  lines.insert(lines.end(), fingers.begin(), fingers.end());
  for (const char* line : {"}", "}", "}", "}", "MOTION", "Frames: 2", "Frame Time: 0.033"}) {
    lines.push_back(line);
  }
  lines.push_back("0 0 0 0 0 0 0 0 0 0 0 0");
  lines.push_back("0 0 0 0 0 0 0 0 0 0 0 0");
  return joinLines(lines);
}

TEST(GestureBvh, FindsArmByOtherNamesAndHandTipByChildren) {
  // One finger joint without channels: the tip is that joint, 10 beyond the wrist.
  ArmTrack track = readBvhText(otherRig({"JOINT RightHandMiddle1", "{", "OFFSET -10 0 0",
                                         "End Site", "{", "OFFSET -3 0 0", "}", "}"}));
  expectPoint(track.frames[0].shoulder, {0, 1, 0});
  expectPoint(track.frames[0].elbow, {-0.30, 1, 0});
  expectPoint(track.frames[0].wrist, {-0.55, 1, 0});
  expectPoint(track.frames[0].hand, {-0.65, 1, 0});
  // Two fingers: the mean of their roots.
  track = readBvhText(
      otherRig({"JOINT Index", "{", "OFFSET -10 2 0", "End Site", "{", "OFFSET -3 0 0", "}", "}",
                "JOINT Ring", "{", "OFFSET -12 -2 0", "End Site", "{", "OFFSET -3 0 0", "}", "}"}));
  expectPoint(track.frames[0].hand, {-0.66, 1, 0});
  // No child and no End Site: the hand joint itself.
  track = readBvhText(otherRig({}));
  expectPoint(track.frames[0].hand, {-0.55, 1, 0});
}

TEST(GestureBvh, BrokenFilesNameFileAndLine) {
  auto edited = [](int line, const std::string& replacement) {
    auto lines = chainLines();
    lines[line - 1] = replacement;
    return joinLines(lines);
  };
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(10, "    JOINT LeftHand")); }, "bad.bvh:21",
                      "no right hand joint (RightHand, RightWrist)"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(6, "  JOINT Forearm")); }, "bad.bvh:21",
                      "no right elbow joint"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(2, "ROOT Hips")); }, "bad.bvh:21",
                      "no right shoulder joint"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(25, "0 0 0 90 0 0 -90 0 0 0 0")); }, "bad.bvh:25",
                      "expected 12 channel values, found 11"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(24, "0 0 0 nan 0 0 0 0 0 0 0 0")); }, "bad.bvh:24",
                      "value 3 is not finite ('nan')"));
  EXPECT_TRUE(
      failsAt([&] { readBvhText(edited(9, "    CHANNELS 3 Zrotaton Yrotation Xrotation")); },
              "bad.bvh:9", "unknown channel 'Zrotaton'"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(8, "    OFFSET 30 zero 0")); }, "bad.bvh:8",
                      "OFFSET is not a number ('zero')"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(23, "Frame Time: 0")); }, "bad.bvh:23",
                      "Frame Time must be positive"));
  EXPECT_TRUE(failsAt([&] { readBvhText(edited(22, "Frames: 2")); }, "bad.bvh:26",
                      "more frame lines than Frames: 2"));
  EXPECT_TRUE(
      failsAt([&] { readBvhText(edited(1, "HIERARCHIE")); }, "bad.bvh:1", "expected 'HIERARCHY'"));
  // Frames: 3 but the file stops after two frame lines.
  auto lines = chainLines();
  lines.pop_back();
  EXPECT_TRUE(failsAt([&] { readBvhText(joinLines(lines)); }, "bad.bvh:26",
                      "file ends after 2 of 3 frames"));
  // Cut inside the hierarchy.
  lines = chainLines();
  lines.resize(12);
  EXPECT_TRUE(failsAt([&] { readBvhText(joinLines(lines)); }, "bad.bvh:13", "file ends early"));
  // A lost closing brace (line 17): the braces pair up wrongly and MOTION (now line 20) sits
  // where a joint or '}' belongs.
  lines = chainLines();
  lines.erase(lines.begin() + 16);
  EXPECT_TRUE(failsAt([&] { readBvhText(joinLines(lines)); }, "bad.bvh:20",
                      "expected JOINT, End Site or '}', found 'MOTION'"));
  lines = chainLines();
  lines.resize(24);
  lines[21] = "Frames: 1";
  EXPECT_TRUE(failsAt([&] { readBvhText(joinLines(lines)); }, "bad.bvh:25", "too few frames"));
  EXPECT_TRUE(failsAt([&] { readBvhText(""); }, "bad.bvh:1", "empty file"));
}

TEST(GestureBvh, ArmJointsMustFormOneChain) {
  // RightForeArm hangs off the root beside RightArm, not below it.
  const std::string text = joinLines({"HIERARCHY",
                                      "ROOT Hips",
                                      "{",
                                      "OFFSET 0 0 0",
                                      "CHANNELS 3 Xposition Yposition Zposition",
                                      "JOINT RightArm",
                                      "{",
                                      "OFFSET -10 0 0",
                                      "End Site",
                                      "{",
                                      "OFFSET -1 0 0",
                                      "}",
                                      "}",
                                      "JOINT RightForeArm",
                                      "{",
                                      "OFFSET 10 0 0",
                                      "JOINT RightHand",
                                      "{",
                                      "OFFSET 5 0 0",
                                      "}",
                                      "}",
                                      "}",
                                      "MOTION",
                                      "Frames: 2",
                                      "Frame Time: 0.033",
                                      "0 0 0",
                                      "0 0 0"});
  EXPECT_TRUE(failsAt([&] { readBvhText(text); }, "bad.bvh:23", "do not form one arm chain"));
}

}  // namespace
}  // namespace shufa::gesture
