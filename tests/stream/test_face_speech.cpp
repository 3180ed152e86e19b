// Blinks and gaze against speech whose loudness is known: talk / pause cycles. Blinks come at a
// human rate, gather in the pauses, never start into loud speech, keep their refractory gap;
// the eyes meet the camera while talking, glance away at pauses, hold their target against the
// head's quick turns and stay within their range.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "runtime/motion/skeleton.h"
#include "runtime/stream/face_animator.h"
#include "runtime/stream/gaze.h"

using namespace motus;

namespace {

// Loudness at t: talk for `talk` s (syllables: 0.9 peaks, 0.2 dips, 5 a second), pause for `pause` s.
float loudness(double t, double talk = 2.0, double pause = 0.7) {
  const double u = std::fmod(t, talk + pause);
  if (u >= talk) return 0.0f;
  return 0.55f + 0.35f * static_cast<float>(std::cos(2 * M_PI * 5 * u));
}

}  // namespace

TEST(FaceSpeech, BlinksComeAtAHumanRateInThePausesAndNeverIntoLoudSpeech) {
  for (uint64_t seed : {1, 2, 3}) {
    Blinker b(seed);
    const double fps = 30, seconds = 180, ahead = 0.27;
    int blinks = 0, in_pause = 0, loud_frames = 0;
    double last_start = -10, min_gap = 1e9;
    float prev = 0;
    for (int f = 0; f < seconds * fps; ++f) {
      const double t = f / fps;
      float next = 0;  // what offline knows of the next 270 ms
      for (double d = 0; d <= ahead; d += 1 / fps) next = std::max(next, loudness(t + d));
      const float w = b.at(t, loudness(t), next);
      if (w > 0.0f && loudness(t) > 0.8f) ++loud_frames;
      if (w > 0.5f && prev <= 0.5f) {
        ++blinks;
        in_pause += loudness(t) == 0.0f;
        min_gap = std::min(min_gap, t - last_start);
        last_start = t;
      }
      prev = w;
    }
    const double per_minute = blinks / (seconds / 60);
    std::printf("face: seed %llu: %.1f blinks a minute, %d of %d in pauses (26 %% of the time), closest %.2f s apart\n",
                static_cast<unsigned long long>(seed), per_minute, in_pause, blinks, min_gap);
    EXPECT_GE(per_minute, 8.0);
    EXPECT_LE(per_minute, 30.0);
    EXPECT_EQ(loud_frames, 0) << "a lid down while the voice is at its loudest";
    EXPECT_GT(in_pause * 2, blinks) << "blinks gather in the pauses";
    EXPECT_GE(min_gap, 0.8 + 0.2) << "the refractory gap";
  }
}

TEST(FaceSpeech, LiveBlinksReopenForALoudSyllable) {
  // Live knows no future: a blink begun in a quiet moment and met by a loud syllable reopens at once.
  Blinker b(4);
  double t = 0;
  float w = 0;
  for (; t < 10 && w < 0.9f; t += 0.01) w = b.at(t, 0.0f);  // quiet until the lid is nearly shut
  ASSERT_GE(w, 0.9f);
  const double loud_from = t;
  for (; t < loud_from + 0.05; t += 0.01) w = b.at(t, 0.95f);
  EXPECT_LT(w, 0.05f) << "still closed 50 ms into a loud syllable";
}

TEST(FaceSpeech, EyesMeetTheCameraWhileTalkingAndGlanceAwayAtPauses) {
  GazeAnimator g(7);
  std::vector<float> talking, pausing;
  int changed = 0, frames = 0;
  float py = 0, pp = 0;
  for (int f = 0; f < 120 * 30; ++f) {
    const double t = f / 30.0;
    float yaw = 0, pitch = 0;
    g.at(t, loudness(t, 3.0, 1.5), 0, 0, yaw, pitch);
    const double u = std::fmod(t, 4.5);
    (u < 3.0 ? talking : pausing).push_back(std::hypot(yaw, pitch));
    changed += f > 0 && (std::abs(yaw - py) > 0.1f || std::abs(pitch - pp) > 0.1f);
    ++frames;
    py = yaw, pp = pitch;
    EXPECT_LE(std::abs(yaw), 30.0f);
    EXPECT_LE(std::abs(pitch), 20.0f);
  }
  auto median = [](std::vector<float> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  auto share_above = [](const std::vector<float>& v, float x) {
    return static_cast<double>(std::count_if(v.begin(), v.end(), [x](float a) { return a > x; })) / v.size();
  };
  std::printf("face: gaze off the camera, median %.1f deg talking, %.1f in pauses; > 6 deg on %.0f %% of pause frames; "
              "changes on %.0f %% of frames (a still head)\n",
              median(talking), median(pausing), 100 * share_above(pausing, 6), 100.0 * changed / frames);
  EXPECT_LT(median(talking), 5.0f) << "mostly at the camera while talking";
  EXPECT_GT(share_above(pausing, 6), 3 * share_above(talking, 6)) << "glances away belong to the pauses";
  EXPECT_GT(changed, frames / 20) << "saccades";
}

TEST(FaceSpeech, EyesHoldTheirTargetAgainstTheHead) {
  GazeAnimator g(9);
  float yaw = 0, pitch = 0;
  for (int f = 0; f < 60; ++f) g.at(f / 30.0, 0.0f, 0, 0, yaw, pitch);  // settled, at rest
  const float rest_yaw = yaw;
  // A quick 12 degree head turn to the avatar's left: the eyes turn right by as much.
  g.at(2.0 + 1 / 30.0, 0.0f, 12.0f, 0, yaw, pitch);
  EXPECT_NEAR(yaw, rest_yaw - 12.0f, 1.5f);
  // Held there: the eyes give back most of it to the head within a few seconds.
  for (int f = 2; f < 6 * 30; ++f) g.at(2.0 + f / 30.0, 0.0f, 12.0f, 0, yaw, pitch);
  EXPECT_GT(yaw, rest_yaw - 12.0f * 0.6f);
  // A 60 degree turn: the eyes stop at their range and the head leads.
  g.at(8.0, 0.0f, 72.0f, 0, yaw, pitch);
  EXPECT_GE(yaw, -30.0f);
  EXPECT_LE(yaw, -29.0f);
}

TEST(FaceSpeech, TheFaceTakesTheHeadFromThePose) {
  Pose p;
  p.rotations.assign(kCanonicalBones, glm::quat(1, 0, 0, 0));
  float yaw = 0, pitch = 0;
  head_direction(p, yaw, pitch);
  EXPECT_NEAR(yaw, 0.0f, 1e-4f);
  EXPECT_NEAR(pitch, 0.0f, 1e-4f);
  // The neck turned 20 degrees toward the avatar's left (+X), the head bowed 10.
  p.rotations[bone_index("Neck")] = glm::angleAxis(glm::radians(20.0f), glm::vec3(0, 1, 0));
  p.rotations[bone_index("Head")] = glm::angleAxis(glm::radians(10.0f), glm::vec3(1, 0, 0));
  head_direction(p, yaw, pitch);
  EXPECT_NEAR(yaw, 20.0f, 0.5f);
  EXPECT_NEAR(pitch, -10.0f, 0.5f);
}
