#include "runtime/vtuber/vmc_pose.h"

#include <stdexcept>
#include <string>

namespace motus::vtuber {

VmcFrame pose_to_vmc(const Pose& pose, const Skeleton& skel, float time) {
  if (static_cast<int>(pose.rotations.size()) != skel.size())
    throw std::invalid_argument("pose has " + std::to_string(pose.rotations.size()) +
                                " rotations, skeleton has " + std::to_string(skel.size()) + " bones");
  VmcFrame f;
  f.time = time;
  f.root_position = to_unity(glm::vec3(pose.root_position.x, 0.0f, pose.root_position.z));
  f.bones.reserve(skel.bones.size());
  for (int i = 0; i < skel.size(); ++i) {
    const Bone& b = skel.bones[i];
    const glm::vec3 local = b.parent < 0 ? glm::vec3(0.0f, pose.root_position.y, 0.0f) : b.offset;
    f.bones.push_back({b.name, to_unity(local), to_unity(glm::normalize(pose.rotations[i]))});
  }
  return f;
}

VmcFrame retargeted_to_vmc(const RetargetPose& pose, const RetargetSkeleton& avatar, float time) {
  if (static_cast<int>(pose.local_rotations.size()) != avatar.size())
    throw std::invalid_argument("retargeted pose has " + std::to_string(pose.local_rotations.size()) +
                                " rotations, the avatar has " + std::to_string(avatar.size()) + " bones");
  VmcFrame f;
  f.time = time;
  f.root_position = to_unity(glm::vec3(pose.root_position.x, 0.0f, pose.root_position.z));
  f.bones.reserve(avatar.bones.size());
  for (int i = 0; i < avatar.size(); ++i) {
    const RetargetBone& b = avatar.bones[i];
    const glm::vec3 local = b.parent < 0 ? glm::vec3(0.0f, pose.root_position.y, 0.0f) : b.rest_translation;
    f.bones.push_back({b.name, to_unity(local), to_unity(glm::normalize(pose.local_rotations[i]))});
  }
  return f;
}

}  // namespace motus::vtuber
