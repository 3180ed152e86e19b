#include "runtime/vtuber/vmc_pose.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace motus::vtuber {
namespace {

// Both skeletons send the same way: the Hips carry the root height as their local position
// (VMC's /Root/Pos takes the ground-plane part), every other bone its rest offset.
template <class Bones, class OffsetOf>
VmcFrame to_vmc(const Bones& bones, const std::vector<glm::quat>& rotations, const glm::vec3& root, float time,
                const char* what, OffsetOf offset_of) {
  if (rotations.size() != bones.size())
    throw std::invalid_argument(std::string(what) + " has " + std::to_string(rotations.size()) + " rotations, " +
                                std::to_string(bones.size()) + " bones expected");
  VmcFrame f;
  f.time = time;
  f.root_position = to_unity(glm::vec3(root.x, 0.0f, root.z));
  f.bones.reserve(bones.size());
  for (size_t i = 0; i < bones.size(); ++i) {
    const auto& b = bones[i];
    const glm::vec3 local = b.parent < 0 ? glm::vec3(0.0f, root.y, 0.0f) : offset_of(b);
    f.bones.push_back({b.name, to_unity(local), to_unity(glm::normalize(rotations[i]))});
  }
  return f;
}

}  // namespace

VmcFrame pose_to_vmc(const Pose& pose, const Skeleton& skel, float time) {
  return to_vmc(skel.bones, pose.rotations, pose.root_position, time, "pose",
                [](const Bone& b) { return b.offset; });
}

VmcFrame retargeted_to_vmc(const RetargetPose& pose, const RetargetSkeleton& avatar, float time) {
  VmcFrame f = to_vmc(avatar.bones, pose.local_rotations, pose.root_position, time, "retargeted pose",
                      [](const RetargetBone& b) { return b.rest_translation; });
  // The solve is in motus space, where a VRM 0.x avatar stands turned 180 degrees from its file.
  // Below the root every local value is in the file's own bone frames, and a receiver (UniVRM)
  // maps the file's axes to Unity's as (the file's turn into motus space, then Unity's X mirror):
  // so the local values go through that same map, and the root's world rotation loses the turn.
  const glm::quat o = glm::normalize(avatar.orientation);
  if (std::abs(std::abs(o.w) - 1.0f) < 1e-7f) return f;  // VRM 1.0: the file's axes are motus space
  const glm::quat inv = glm::inverse(o);
  for (size_t i = 0; i < f.bones.size(); ++i) {
    const RetargetBone& b = avatar.bones[i];
    const glm::quat q = glm::normalize(pose.local_rotations[i]);
    if (b.parent < 0) {
      f.bones[i].rotation = to_unity(glm::normalize(q * inv));
    } else {
      f.bones[i].position = to_unity(o * b.rest_translation);
      f.bones[i].rotation = to_unity(glm::normalize(o * q * inv));
    }
  }
  return f;
}

void add_retargeted_eyes(VmcFrame& f, const RetargetSkeleton& avatar, const FaceWeights& face) {
  if (!avatar.eyes.present || !face.valid) return;
  const glm::quat o = glm::normalize(avatar.orientation);
  const bool vrm0 = std::abs(std::abs(o.w) - 1.0f) >= 1e-7f;
  const glm::quat h = glm::normalize(avatar.eyes.head_rest_world);
  for (int e = 0; e < 2; ++e) {
    float yaw = 0, pitch = 0;
    eye_angles(face, e == 0, avatar.eyes.ranges, yaw, pitch);
    // The look turns the eye about the head's up and side (motus axes at rest); in the Head's
    // frame that is h^-1 g h, ahead of the eye's own rest rotation.
    const glm::quat g = glm::angleAxis(glm::radians(yaw), glm::vec3(0, 1, 0)) * glm::angleAxis(glm::radians(-pitch), glm::vec3(1, 0, 0));
    const RetargetBone& b = avatar.eyes.bones[e];
    const glm::quat q = glm::normalize(glm::inverse(h) * g * h * b.rest_rotation);
    // As retargeted_to_vmc sends every bone below the root: a VRM 0.x file's turn taken back out.
    if (vrm0)
      f.bones.push_back({b.name, to_unity(o * b.rest_translation), to_unity(glm::normalize(o * q * glm::inverse(o)))});
    else
      f.bones.push_back({b.name, to_unity(b.rest_translation), to_unity(q)});
  }
}

}  // namespace motus::vtuber
