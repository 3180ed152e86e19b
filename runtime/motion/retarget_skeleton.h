// The avatar side of retargeting, as plain data so any loader (the VRM loader, a test, a
// host app) can fill it without GL: bone names (Unity HumanBodyBones, as VRM humanoid bones map
// to), parents, and the rest pose as local transforms. The rest may be any pose (T or A);
// local rotations need not be identity.
#pragma once
#include <string>
#include <string_view>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "runtime/motion/face_weights.h"

namespace motus {

struct RetargetBone {
  std::string name;
  int parent = -1;  // index, parents before children
  glm::vec3 rest_translation{0.0f};  // relative to the parent, in the parent's frame; root: world
  glm::quat rest_rotation{1, 0, 0, 0};  // local rest rotation
};

// The avatar's eye bones, when it looks by bone (VRM lookAt type bone), kept beside the solved
// skeleton: their rest relative to the Head (as the skeleton's bones are stored), the Head's
// rest world rotation (the look turns about its axes) and the file's range maps.
struct RetargetEyes {
  bool present = false;
  RetargetBone bones[2];  // LeftEye, RightEye
  glm::quat head_rest_world{1, 0, 0, 0};
  LookRanges ranges = LookRanges::bones();
};

struct RetargetSkeleton {
  std::vector<RetargetBone> bones;
  RetargetEyes eyes;  // not part of the solve
  // The turn from the avatar file's own axes to motus space (Y up, facing +Z) that the root's rest
  // rotation includes: 180 degrees about Y for VRM 0.x, identity for VRM 1.0. A receiver loads
  // the file in its own axes, so the VMC stream takes it back out (vmc_pose.h).
  glm::quat orientation{1, 0, 0, 0};
  int find(std::string_view name) const;  // -1 when absent
  int size() const { return static_cast<int>(bones.size()); }
};

// A frame on the avatar: local rotations that replace each bone's rest_rotation, and the root's
// world position.
struct RetargetPose {
  glm::vec3 root_position{0.0f};
  std::vector<glm::quat> local_rotations;
};

struct AvatarGlobal {
  glm::quat rotation{1, 0, 0, 0};
  glm::vec3 position{0.0f};
};
// Forward kinematics on the avatar (rest pose when `local` is null).
std::vector<AvatarGlobal> avatar_fk(const RetargetSkeleton& skel, const glm::vec3& root_position,
                                    const glm::quat* local);

}  // namespace motus
