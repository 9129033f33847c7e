// The skeleton-to-stroke steps: the elbow angle, the straight-arm filter, motion start and
// stop from the hand's speed, and the planar path.
#include "gesture/gesture.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace shufa::gesture {
namespace {

constexpr double kRate = 30;  // Hz, as Kinect

/// An arm whose elbow makes `elbow_deg` and whose hand is at `hand`. The arm's shape is built
/// with the shoulder at the origin (upper arm 0.3 m towards the camera, forearm 0.25 m and
/// hand 0.08 m raised by 180 - elbow_deg) and then moved so the hand lands on `hand`: the
/// tests choose the hand path and the elbow angle independently.
ArmFrame armFrame(int index, cv::Point2d hand, double elbow_deg, double hand_z = 2.0) {
  const double bend = (180 - elbow_deg) * CV_PI / 180;
  const cv::Point3d upper(0, 0, -1);
  const cv::Point3d fore = std::cos(bend) * upper + std::sin(bend) * cv::Point3d(0, 1, 0);
  const cv::Point3d elbow = 0.3 * upper, wrist = elbow + 0.25 * fore;
  const cv::Point3d tip = wrist + 0.08 * fore;
  const cv::Point3d shift = cv::Point3d(hand.x, hand.y, hand_z) - tip;
  // Sub-millimetre jitter, as a Kinect's joints have.
  const cv::Point3d jitter(0.0005 * std::sin(2.3 * index), 0.0005 * std::cos(1.7 * index), 0);
  return {index / kRate, shift, elbow + shift, wrist + shift, tip + shift + jitter};
}

/// Hand still at `from` until frame `start`, then at constant speed to `to` at frame `stop`,
/// still until the last frame; the elbow angle of each frame from `elbow`.
ArmTrack recording(int frames, int start, int stop, cv::Point2d from, cv::Point2d to,
                   const std::function<double(int)>& elbow) {
  ArmTrack track{"msrc12", {}};
  for (int i = 0; i < frames; ++i) {
    const double s = std::clamp(static_cast<double>(i - start) / (stop - start), 0.0, 1.0);
    track.frames.push_back(armFrame(i, from + s * (to - from), elbow(i)));
  }
  return track;
}

double frameOf(double time_s) { return time_s * kRate; }

TEST(GestureElbowAngle, StraightBentAndDegenerate) {
  ArmFrame frame;
  frame.shoulder = {0, 0, 0};
  frame.elbow = {1, 0, 0};
  frame.wrist = {2, 0, 0};
  EXPECT_NEAR(elbowAngleDeg(frame), 180, 1e-9);
  frame.wrist = {1, 3, 0};
  EXPECT_NEAR(elbowAngleDeg(frame), 90, 1e-9);
  // The forearm turned 30 degrees off the upper arm's line: interior angle 150.
  frame.wrist = {1 + std::cos(CV_PI / 6), std::sin(CV_PI / 6), 0};
  EXPECT_NEAR(elbowAngleDeg(frame), 150, 1e-9);
  frame.wrist = frame.elbow;
  EXPECT_TRUE(std::isnan(elbowAngleDeg(frame)));
  // The test helper builds the angle it is asked for.
  EXPECT_NEAR(elbowAngleDeg(armFrame(0, {0, 0}, 123)), 123, 1e-9);
}

TEST(GestureMotion, StartAndStopFoundNearTheStillPeriods) {
  // Still for frames 0-30, moving 30-60 (0.4 m right, 0.2 m down), still for 61-99.
  const ArmTrack track = recording(100, 30, 60, {0.0, 1.2}, {0.4, 1.0}, [](int) { return 175; });
  const Trajectory motion = writingMotion(track, {}, "take1.csv");
  EXPECT_EQ(motion.source, "msrc12");
  EXPECT_EQ(motion.units, "m");
  EXPECT_FALSE(motion.y_down);
  ASSERT_FALSE(motion.samples.empty());
  EXPECT_NEAR(frameOf(motion.samples.front().time_s), 30, 2);
  EXPECT_NEAR(frameOf(motion.samples.back().time_s), 60, 2);
  // The hand's path in camera x, y, from (0, 1.2) to (0.4, 1.0), in metres.
  EXPECT_NEAR(motion.samples.front().x, 0.0, 0.02);
  EXPECT_NEAR(motion.samples.front().y, 1.2, 0.01);
  EXPECT_NEAR(motion.samples.back().x, 0.4, 0.02);
  EXPECT_NEAR(motion.samples.back().y, 1.0, 0.01);
  ASSERT_TRUE(motion.samples.front().z.has_value());
  EXPECT_NEAR(*motion.samples.front().z, 2.0, 0.001);
}

TEST(GestureMotion, OtherStartAndStop) {
  // A short still head and a long tail; a vertical stroke (x unchanged).
  const ArmTrack track = recording(90, 12, 50, {0.1, 1.5}, {0.1, 0.9}, [](int) { return 170; });
  const Trajectory motion = writingMotion(track, {}, "take2.csv");
  EXPECT_NEAR(frameOf(motion.samples.front().time_s), 12, 2);
  EXPECT_NEAR(frameOf(motion.samples.back().time_s), 50, 2);
}

TEST(GestureMotion, StraightArmAcceptedBentArmRejected) {
  const auto straight = recording(100, 30, 60, {0, 1.2}, {0.4, 1.2}, [](int) { return 170; });
  EXPECT_NO_THROW(writingMotion(straight, {}, "straight.csv"));
  const auto bent = recording(100, 30, 60, {0, 1.2}, {0.4, 1.2}, [](int) { return 100; });
  try {
    writingMotion(bent, {}, "bent.csv");
    FAIL() << "a bent-arm gesture was accepted";
  } catch (const GestureError& error) {
    const std::string message = error.what();
    EXPECT_EQ(message.rfind("bent.csv: arm not straight", 0), 0u) << message;
    EXPECT_NE(message.find(" only 0% of frames"), std::string::npos) << message;
  }
}

TEST(GestureMotion, ElbowThresholdAndShare) {
  auto constant = [](double angle) { return [angle](int) { return angle; }; };
  const auto at160 = recording(100, 30, 60, {0, 1.2}, {0.4, 1.2}, constant(160));
  const auto at140 = recording(100, 30, 60, {0, 1.2}, {0.4, 1.2}, constant(140));
  EXPECT_NO_THROW(writingMotion(at160, {}, "a.csv"));  // default threshold 150
  EXPECT_THROW(writingMotion(at140, {}, "b.csv"), GestureError);
  GestureParams lenient;
  lenient.min_elbow_angle_deg = 130;
  EXPECT_NO_THROW(writingMotion(at140, lenient, "b.csv"));

  // Straight for the first half of the motion, bent for the second: about half straight.
  const auto half =
      recording(100, 30, 60, {0, 1.2}, {0.4, 1.2}, [](int i) { return i < 45 ? 175.0 : 120.0; });
  EXPECT_THROW(writingMotion(half, {}, "half.csv"), GestureError);  // needs 80%
  GestureParams share;
  share.min_straight_share = 0.4;
  EXPECT_NO_THROW(writingMotion(half, share, "half.csv"));
}

TEST(GestureMotion, PicksTheStraightStrokeOverABentMove) {
  // Frames 10-25: the hand moves with the elbow at 90 degrees (raising the arm); still; frames
  // 50-80: the stroke, arm straight. The angle switches while the hand is still (frame 40).
  ArmTrack track{"ntu", {}};
  for (int i = 0; i < 100; ++i) {
    const double raise = std::clamp((i - 10) / 15.0, 0.0, 1.0);
    const double stroke = std::clamp((i - 50) / 30.0, 0.0, 1.0);
    const cv::Point2d hand(0.1 * raise + 0.3 * stroke, 1.0 + 0.2 * raise);
    track.frames.push_back(armFrame(i, hand, i < 40 ? 90 : 178));
  }
  const Trajectory motion = writingMotion(track, {}, "two.skeleton");
  EXPECT_EQ(motion.source, "ntu");
  EXPECT_NEAR(frameOf(motion.samples.front().time_s), 50, 2);
  EXPECT_NEAR(frameOf(motion.samples.back().time_s), 80, 2);
}

TEST(GestureMotion, LongestStraightMotionWins) {
  // Two straight motions: 0.1 m (frames 10-25) and 0.4 m (frames 50-80).
  ArmTrack track{"bvh", {}};
  for (int i = 0; i < 100; ++i) {
    const double first = std::clamp((i - 10) / 15.0, 0.0, 1.0);
    const double second = std::clamp((i - 50) / 30.0, 0.0, 1.0);
    track.frames.push_back(armFrame(i, {0.1 * first + 0.4 * second, 1.0}, 178));
  }
  const Trajectory motion = writingMotion(track, {}, "two.bvh");
  EXPECT_NEAR(frameOf(motion.samples.front().time_s), 50, 2);
  EXPECT_NEAR(motion.samples.back().x - motion.samples.front().x, 0.4, 0.03);
}

TEST(GestureMotion, MotionTowardsTheCameraIsNotWriting) {
  // Frames 10-20: the hand pushes 0.5 m towards the camera (1.5 m/s, no x or y change);
  // frames 50-80: a 0.2 m stroke sideways (0.2 m/s). Measured in 3-D the push would set the
  // peak and the stroke (13% of it) would fall under the 20% threshold; in the frontal plane
  // the stroke is the only motion.
  ArmTrack track{"msrc12", {}};
  for (int i = 0; i < 100; ++i) {
    const double push = std::clamp((i - 10) / 10.0, 0.0, 1.0);
    const double stroke = std::clamp((i - 50) / 30.0, 0.0, 1.0);
    track.frames.push_back(armFrame(i, {0.2 * stroke, 1.0}, 178, 2.5 - 0.5 * push));
  }
  const Trajectory motion = writingMotion(track, {}, "push.csv");
  EXPECT_NEAR(frameOf(motion.samples.front().time_s), 50, 2);
  EXPECT_NEAR(frameOf(motion.samples.back().time_s), 80, 2);
}

TEST(GestureMotion, RejectsStillShortAndBrokenTracks) {
  const auto still = recording(50, 60, 70, {0, 1}, {0.3, 1}, [](int) { return 175; });
  ArmTrack frozen = still;
  for (auto& frame : frozen.frames) frame.hand = frozen.frames[0].hand;  // no jitter either
  EXPECT_THROW(
      {
        try {
          writingMotion(frozen, {}, "still.csv");
        } catch (const GestureError& error) {
          EXPECT_STREQ(error.what(), "still.csv: the hand never moves");
          throw;
        }
      },
      GestureError);
  ArmTrack short_track = recording(4, 1, 3, {0, 1}, {0.3, 1}, [](int) { return 175; });
  EXPECT_THROW(writingMotion(short_track, {}, "short.csv"), GestureError);
  // A one-frame twitch: the smoothed speed passes 20% of its peak on frames 29-32 only (by
  // hand: speeds 0, .75, .75, 0 m/s at frames 29-32, averaged over 3 frames .25, .5, .5, .25
  // with 0 at 28 and 33), 4 frames, too short for min_frames = 5.
  const auto blip = recording(60, 30, 31, {0, 1}, {0.05, 1}, [](int) { return 175; });
  try {
    writingMotion(blip, {}, "blip.csv");
    FAIL() << "a 3-frame motion was accepted";
  } catch (const GestureError& error) {
    EXPECT_NE(std::string(error.what()).find("no writing motion of at least 5 frames"),
              std::string::npos)
        << error.what();
  }
  ArmTrack backwards = recording(20, 5, 15, {0, 1}, {0.3, 1}, [](int) { return 175; });
  backwards.frames[7].time_s = backwards.frames[6].time_s;
  EXPECT_THROW(writingMotion(backwards, {}, "time.csv"), GestureError);
  GestureParams bad;
  bad.start_speed_ratio = 0;
  EXPECT_THROW(writingMotion(backwards, bad, "x"), std::invalid_argument);
}

Sample sampleAt(double t, double x, double y) {
  Sample sample;
  sample.time_s = t;
  sample.x = x;
  sample.y = y;
  return sample;
}

TEST(GestureMotion, PlanarPathTurnsSkeletonYDown) {
  Trajectory skeleton{"msrc12", "m", false, "", {}};
  skeleton.samples.push_back(sampleAt(0, 0.5, 1.2));
  skeleton.samples.push_back(sampleAt(0.1, 0.6, 1.4));
  const auto path = planarPath(skeleton);
  ASSERT_EQ(path.size(), 2u);
  EXPECT_EQ(path[1], cv::Point2d(0.6, -1.4));  // up in the camera is up on the page: -y
  Trajectory screen{"pointer", "px", true, "pen", {}};
  screen.samples.push_back(sampleAt(0, 10, 20));
  EXPECT_EQ(planarPath(screen)[0], cv::Point2d(10, 20));
}

}  // namespace
}  // namespace shufa::gesture
