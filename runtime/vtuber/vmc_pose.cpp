#include "runtime/vtuber/vmc_pose.h"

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
  return to_vmc(avatar.bones, pose.local_rotations, pose.root_position, time, "retargeted pose",
                [](const RetargetBone& b) { return b.rest_translation; });
}

}  // namespace motus::vtuber
