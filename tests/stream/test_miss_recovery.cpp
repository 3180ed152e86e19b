// The live miss path as a pure state machine, frame by frame: the model's pose when it is there;
// a hold from the last published pose while it is not, each late window counted once; a
// smoothstep blend back over blend_back frames when it returns; a window skipped unrun counted
// once, and not again if its frames were already held.
#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>

#include "runtime/motion/skeleton.h"
#include "runtime/stream/blend.h"
#include "runtime/stream/miss_recovery.h"

using namespace motus;

namespace {

Pose rest_pose() {
  Pose p;
  p.root_position = canonical_skeleton().bones[0].offset;
  p.rotations.assign(kCanonicalBones, glm::quat(1, 0, 0, 0));
  return p;
}

Pose turned(float degrees) {
  Pose p = rest_pose();
  p.rotations[bone_index("Head")] = glm::angleAxis(glm::radians(degrees), glm::vec3(0, 1, 0));
  return p;
}

float head_degrees(const Pose& p) { return glm::degrees(glm::angle(p.rotations[bone_index("Head")])); }

}  // namespace

TEST(MissRecovery, HoldsCountsOnceAndBlendsBack) {
  const IdleMotion idle(rest_pose());
  MissRecovery r(4);
  const Pose model = turned(30);
  PoseSource src;
  bool missed = false;

  // On time: the model's pose, untouched.
  Pose out = r.next(0, &model, nullptr, idle, 0, src, missed);
  EXPECT_EQ(src, PoseSource::kModel);
  EXPECT_FALSE(missed);
  EXPECT_FLOAT_EQ(head_degrees(out), 30.0f);

  // Window 1 is late for frames 1..5: held from the last published pose (40 degrees here, not
  // the model's 30), counted once for the window, easing toward idle.
  const Pose last = turned(40);
  int misses = 0;
  float prev = 1e9f;
  for (int64_t f = 1; f <= 5; ++f) {
    out = r.next(f, nullptr, &last, idle, 1, src, missed);
    EXPECT_EQ(src, PoseSource::kHold);
    misses += missed;
    const float d = head_degrees(out);
    EXPECT_LE(d, 40.0f + 1e-3f);
    EXPECT_LE(d, prev + 1e-4f) << "the hold eases toward idle, never away";
    prev = d;
  }
  EXPECT_EQ(misses, 1);
  EXPECT_TRUE(r.holding());
  EXPECT_FALSE(r.skipped(1)) << "a held window is not counted again when skipped";
  EXPECT_TRUE(r.skipped(2));
  EXPECT_FALSE(r.skipped(2));

  // Back: blend_back = 4 frames of kBlendIn with the model's weight rising, then the model.
  const Pose held_next = hold_toward_idle(last, idle, 6, 5);
  double w_prev = 0;
  for (int64_t f = 6; f < 10; ++f) {
    out = r.next(f, &model, &last, idle, 3, src, missed);
    EXPECT_EQ(src, PoseSource::kBlendIn) << f;
    const double w = smoothstep01(static_cast<double>(f - 6 + 1) / 4);
    EXPECT_GT(w, w_prev);
    w_prev = w;
    if (f == 6) {
      const Pose want = blend_poses(held_next, model, w);
      EXPECT_NEAR(head_degrees(out), head_degrees(want), 1e-3f);
    }
  }
  EXPECT_FLOAT_EQ(static_cast<float>(w_prev), 1.0f) << "the blend ends on the model";
  out = r.next(10, &model, &last, idle, 3, src, missed);
  EXPECT_EQ(src, PoseSource::kModel);
  EXPECT_FALSE(r.holding());
}

TEST(MissRecovery, AMissDuringTheBlendHoldsFromWhereItGot) {
  const IdleMotion idle(rest_pose());
  MissRecovery r(8);
  const Pose model = turned(20), last = turned(50);
  PoseSource src;
  bool missed = false;
  r.next(0, nullptr, &last, idle, 0, src, missed);  // held from the start
  EXPECT_TRUE(missed);
  r.next(1, &model, &last, idle, 1, src, missed);  // back: blending
  EXPECT_EQ(src, PoseSource::kBlendIn);
  const Pose mid = turned(35);  // what was published then
  Pose out = r.next(2, nullptr, &mid, idle, 1, src, missed);
  EXPECT_EQ(src, PoseSource::kHold);
  EXPECT_TRUE(missed) << "window 1 misses here: a new window";
  EXPECT_NEAR(head_degrees(out), 35.0f, 0.5f) << "the new hold starts from the last published pose";
  // Back again: a fresh blend of the full length.
  int blend = 0;
  for (int64_t f = 3; f < 20; ++f) {
    r.next(f, &model, &mid, idle, 2, src, missed);
    blend += src == PoseSource::kBlendIn;
  }
  EXPECT_EQ(blend, 8);
}

TEST(MissRecovery, WithoutAnyPoseYetTheHoldStartsAtIdle) {
  const IdleMotion idle(turned(10));
  MissRecovery r(4);
  PoseSource src;
  bool missed = false;
  const Pose out = r.next(0, nullptr, nullptr, idle, 0, src, missed);
  EXPECT_EQ(src, PoseSource::kHold);
  EXPECT_NEAR(head_degrees(out), head_degrees(idle.at(0)), 1e-3f);
}
