// Retargeting canonical motion onto an avatar with other proportions and an A-pose rest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "runtime/motion/fk.h"
#include "runtime/motion/retarget_solver.h"
#include "runtime/motion/skeleton.h"

#include "gesture_fixture.h"

namespace motus {
namespace {

// The canonical skeleton with a longer spine, long upper arms, short forearms, big hands and
// the arms resting 40 degrees down (A-pose).
RetargetSkeleton a_pose_avatar() {
  const Skeleton& c = canonical_skeleton();
  RetargetSkeleton a;
  for (const Bone& b : c.bones) {
    RetargetBone r;
    r.name = b.name;
    r.parent = b.parent;
    float s = 1.0f;
    if (b.name == "Spine" || b.name == "Chest" || b.name == "UpperChest") s = 1.15f;
    if (b.name.find("LowerArm") != std::string::npos) s = 1.3f;  // the upper arm's length
    if (b.name.find("Hand") != std::string::npos && b.name.find("Hand") + 4 == b.name.size()) s = 0.75f;  // forearm
    if (b.name.find("Proximal") != std::string::npos) s = 1.2f;
    r.rest_translation = b.offset * s;
    if (b.name == "LeftUpperArm") r.rest_rotation = glm::angleAxis(glm::radians(-40.0f), glm::vec3(0, 0, 1));
    if (b.name == "RightUpperArm") r.rest_rotation = glm::angleAxis(glm::radians(40.0f), glm::vec3(0, 0, 1));
    a.bones.push_back(r);
  }
  a.bones[0].rest_translation = {0, 1.05f, 0};
  return a;
}

using test::gesture;

glm::vec3 avatar_hand_rel_chest(const RetargetSkeleton& a, const RetargetPose& rp, const std::string& side) {
  const auto g = avatar_fk(a, rp.root_position, rp.local_rotations.data());
  return g[a.find(side + "Hand")].position - g[a.find("UpperChest")].position;
}

glm::vec3 canon_hand_rel_chest(const Pose& p, const std::string& side) {
  const auto g = forward_kinematics(p);
  return g[bone_index(side + "Hand")].position - g[bone_index("UpperChest")].position;
}

TEST(Retarget, HandsFollowScaledCanonicalOnAPoseAvatar) {
  const RetargetSkeleton avatar = a_pose_avatar();
  Retargeter rt(avatar);
  const int frames = 90;
  double max_err = 0, max_err_copy = 0;
  std::vector<glm::vec3> hand_a, hand_c;
  for (int t = 0; t < frames; ++t) {
    const Pose p = gesture(t);
    RetargetFrameStats st;
    const RetargetPose sol = rt.solve(p, &st);
    EXPECT_LE(st.final_cost, st.initial_cost + 1e-12);
    const RetargetPose copy = rt.direction_copy(p);
    for (const std::string side : {"Left", "Right"}) {
      const glm::vec3 target = canon_hand_rel_chest(p, side) * static_cast<float>(rt.arm_scale(side == "Left"));
      max_err = std::max(max_err, double(glm::length(avatar_hand_rel_chest(avatar, sol, side) - target)));
      max_err_copy = std::max(max_err_copy, double(glm::length(avatar_hand_rel_chest(avatar, copy, side) - target)));
    }
    hand_a.push_back(avatar_hand_rel_chest(avatar, sol, "Left"));
    hand_c.push_back(canon_hand_rel_chest(p, "Left") * static_cast<float>(rt.arm_scale(true)));
  }
  // The avatar's forearm/upper-arm ratio differs, so copying directions misplaces the hands;
  // the solve must bring them within 2 cm of the scaled canonical hands.
  RecordProperty("max_err_cm", std::to_string(max_err * 100));
  RecordProperty("max_err_copy_cm", std::to_string(max_err_copy * 100));
  std::printf("hand error: solved %.2f cm, direction copy %.2f cm\n", max_err * 100, max_err_copy * 100);
  EXPECT_GT(max_err_copy, 0.04);
  EXPECT_LT(max_err, 0.02);
  EXPECT_LT(max_err, 0.5 * max_err_copy);
  // No jitter: the avatar hand's acceleration stays within that of the scaled source.
  double acc_a = 0, acc_c = 0;
  for (int t = 1; t + 1 < frames; ++t) {
    acc_a = std::max(acc_a, double(glm::length(hand_a[t + 1] - 2.0f * hand_a[t] + hand_a[t - 1])));
    acc_c = std::max(acc_c, double(glm::length(hand_c[t + 1] - 2.0f * hand_c[t] + hand_c[t - 1])));
  }
  EXPECT_GT(acc_c, 0.0);
  EXPECT_LT(acc_a, 1.5 * acc_c + 1e-4);
}

TEST(Retarget, RestPoseMapsToAvatarRest) {
  const RetargetSkeleton avatar = a_pose_avatar();
  Retargeter rt(avatar);
  Pose rest;
  rest.root_position = canonical_skeleton().bones[0].offset;
  rest.rotations.assign(kCanonicalBones, glm::quat(1, 0, 0, 0));
  const RetargetPose sol = rt.direction_copy(rest);
  // The canonical T-pose puts the avatar's arms horizontal: the A-pose rest rotates up 40 deg.
  const auto g = avatar_fk(avatar, sol.root_position, sol.local_rotations.data());
  const glm::vec3 arm = g[avatar.find("LeftLowerArm")].position - g[avatar.find("LeftUpperArm")].position;
  EXPECT_NEAR(glm::normalize(arm).y, 0.0f, 1e-4f);
  EXPECT_GT(arm.x, 0.0f);
  // Spine and legs had identity rest: they stay at rest.
  EXPECT_NEAR(std::abs(sol.local_rotations[avatar.find("Spine")].w), 1.0f, 1e-5f);
  EXPECT_NEAR(sol.root_position.y, 1.05f, 1e-5f);  // hips height scaled to the avatar
}

TEST(Retarget, ElbowLimitHolds) {
  const RetargetSkeleton avatar = a_pose_avatar();
  RetargetOptions o;
  o.w_hand = 0.5;  // let the limit win over a target the arm cannot reach anyway
  Retargeter rt(avatar, o);
  Pose p = gesture(0);
  p.rotations[bone_index("LeftLowerArm")] = glm::angleAxis(glm::radians(178.0f), glm::vec3(0, 1, 0));
  const RetargetPose sol = rt.solve(p);
  const glm::quat rel = glm::inverse(avatar.bones[avatar.find("LeftLowerArm")].rest_rotation) *
                        sol.local_rotations[avatar.find("LeftLowerArm")];
  const double angle = 2.0 * std::acos(std::min(1.0f, std::abs(rel.w)));
  EXPECT_LT(glm::degrees(angle), 165.0);
}

TEST(Retarget, RejectsBadAvatars) {
  RetargetSkeleton s;
  EXPECT_ANY_THROW(Retargeter{s});
  s.bones.push_back({"Spine", -1, {}, {}});
  EXPECT_ANY_THROW(Retargeter{s});
  s.bones[0].name = "Hips";
  s.bones.push_back({"Spine", 5, {}, {}});
  EXPECT_ANY_THROW(Retargeter{s});
}

}  // namespace
}  // namespace motus
