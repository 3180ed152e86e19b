#include "runtime/stream/live_idle.h"

#include <cmath>

#include <glm/gtc/quaternion.hpp>

#include "runtime/motion/skeleton.h"
#include "runtime/stream/blend.h"

namespace motus {

namespace {
constexpr double kPi = 3.14159265358979323846;

void set_rot(Pose& p, const char* bone, const glm::quat& q) {
  const int i = bone_index(bone);
  if (i >= 0) p.rotations[i] = q;
}
glm::quat axis_angle(float deg, glm::vec3 axis) { return glm::angleAxis(glm::radians(deg), axis); }
}  // namespace

Pose IdleMotion::relaxed_pose() {
  Pose p;
  const Skeleton& sk = canonical_skeleton();
  p.rotations.assign(sk.size(), glm::quat(1, 0, 0, 0));
  p.root_position = sk.bones[0].offset;
  // The T-pose arm points along +X (left) / -X (right); a rotation about Z lowers it.
  set_rot(p, "LeftUpperArm", axis_angle(-72.0f, {0, 0, 1}) * axis_angle(8.0f, {0, 1, 0}));
  set_rot(p, "RightUpperArm", axis_angle(72.0f, {0, 0, 1}) * axis_angle(-8.0f, {0, 1, 0}));
  set_rot(p, "LeftLowerArm", axis_angle(-12.0f, {0, 1, 0}));
  set_rot(p, "RightLowerArm", axis_angle(12.0f, {0, 1, 0}));
  set_rot(p, "LeftHand", axis_angle(-8.0f, {0, 0, 1}));
  set_rot(p, "RightHand", axis_angle(8.0f, {0, 0, 1}));
  return p;
}

IdleMotion::IdleMotion(const Pose& base) : base_(base.rotations.empty() ? relaxed_pose() : base) {
  chest_ = bone_index("Chest");
  neck_ = bone_index("Neck");
  head_ = bone_index("Head");
}

Pose IdleMotion::at(int64_t frame) const {
  Pose p;
  at_into(frame, p);
  return p;
}

void IdleMotion::at_into(int64_t frame, Pose& p) const {
  p.root_position = base_.root_position;
  p.rotations.assign(base_.rotations.begin(), base_.rotations.end());
  const double t = static_cast<double>(frame) / 30.0;
  // Breathing about 15 breaths a minute; sway on incommensurate periods so it never loops visibly.
  const float breath = static_cast<float>(1.2 * std::sin(2 * kPi * t / 4.0));
  const float sway = static_cast<float>(1.5 * std::sin(2 * kPi * t / 7.3) + 0.6 * std::sin(2 * kPi * t / 3.1));
  const float nod = static_cast<float>(0.8 * std::sin(2 * kPi * t / 5.7));
  if (chest_ >= 0) p.rotations[chest_] = p.rotations[chest_] * axis_angle(breath, {1, 0, 0});
  if (neck_ >= 0) p.rotations[neck_] = p.rotations[neck_] * axis_angle(nod, {1, 0, 0});
  if (head_ >= 0) p.rotations[head_] = p.rotations[head_] * axis_angle(sway, {0, 1, 0});
}

Pose hold_toward_idle(const Pose& from, const IdleMotion& idle, int64_t frame, int64_t frames_since, double tau_s) {
  Pose target, out;
  hold_toward_idle_into(from, idle, frame, frames_since, target, out, tau_s);
  return out;
}

void hold_toward_idle_into(const Pose& from, const IdleMotion& idle, int64_t frame, int64_t frames_since, Pose& target,
                           Pose& out, double tau_s) {
  // A smoothstep over 3 tau: zero velocity where the hold starts and where it reaches idle.
  const double t = static_cast<double>(frames_since) / 30.0;
  const double w = smoothstep01(t / (3.0 * tau_s));
  idle.at_into(frame, target);
  // Keep the avatar where it stands: only the pose relaxes, not the root's horizontal place.
  target.root_position.x = from.root_position.x;
  target.root_position.z = from.root_position.z;
  blend_poses_into(from, target, w, out);
}

}  // namespace motus

namespace motus {

Pose apply_idle(const Pose& pose, const IdleMotion& idle, int64_t frame, double w) {
  Pose out = pose, target;
  apply_idle_in_place(out, idle, frame, w, target);
  return out;
}

void apply_idle_in_place(Pose& pose, const IdleMotion& idle, int64_t frame, double w, Pose& target) {
  if (w <= 0.0) return;
  idle.at_into(frame, target);
  target.root_position.x = pose.root_position.x;
  target.root_position.z = pose.root_position.z;
  blend_poses_into(pose, target, smoothstep01(w), pose);
}

}  // namespace motus
