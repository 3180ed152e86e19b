#include "runtime/motion/retarget_skeleton.h"

namespace motus {

int RetargetSkeleton::find(std::string_view name) const {
  for (int i = 0; i < size(); ++i)
    if (bones[i].name == name) return i;
  return -1;
}

std::vector<AvatarGlobal> avatar_fk(const RetargetSkeleton& skel, const glm::vec3& root_position,
                                    const glm::quat* local) {
  std::vector<AvatarGlobal> g(skel.bones.size());
  for (int i = 0; i < skel.size(); ++i) {
    const RetargetBone& b = skel.bones[i];
    const glm::quat l = local ? local[i] : b.rest_rotation;
    if (b.parent < 0) {
      g[i].position = local ? root_position : b.rest_translation;
      g[i].rotation = l;
    } else {
      g[i].position = g[b.parent].position + g[b.parent].rotation * b.rest_translation;
      g[i].rotation = g[b.parent].rotation * l;
    }
  }
  return g;
}

}  // namespace motus
