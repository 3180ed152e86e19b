#include "runtime/motion/fk.h"

#include <glm/gtc/matrix_transform.hpp>

namespace motus {

std::vector<GlobalTransform> forward_kinematics(const Skeleton& skel, const glm::vec3& root_position,
                                                const glm::quat* local_rotations) {
  std::vector<GlobalTransform> g(skel.bones.size());
  for (int i = 0; i < skel.size(); ++i) {
    const Bone& b = skel.bones[i];
    if (b.parent < 0) {
      g[i].rotation = local_rotations[i];
      g[i].position = root_position;
    } else {
      const GlobalTransform& p = g[b.parent];
      g[i].rotation = p.rotation * local_rotations[i];
      g[i].position = p.position + p.rotation * b.offset;
    }
  }
  return g;
}

std::vector<GlobalTransform> forward_kinematics(const Pose& pose) {
  return forward_kinematics(canonical_skeleton(), pose.root_position, pose.rotations.data());
}

std::vector<glm::mat4> global_matrices(const Pose& pose) {
  auto g = forward_kinematics(pose);
  std::vector<glm::mat4> m(g.size());
  for (size_t i = 0; i < g.size(); ++i)
    m[i] = glm::translate(glm::mat4(1.0f), g[i].position) * glm::mat4_cast(g[i].rotation);
  return m;
}

}  // namespace motus
