// Forward kinematics on the canonical skeleton (or any Skeleton with matching rotations).
#pragma once
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>

#include "runtime/motion/clip.h"

namespace motus {

struct GlobalTransform {
  glm::quat rotation{1, 0, 0, 0};
  glm::vec3 position{0.0f};
};

// World rotation and position of every bone. `root_position` replaces the root's rest offset.
std::vector<GlobalTransform> forward_kinematics(const Skeleton& skel, const glm::vec3& root_position,
                                                const glm::quat* local_rotations);
std::vector<GlobalTransform> forward_kinematics(const Pose& pose);  // canonical skeleton
std::vector<glm::mat4> global_matrices(const Pose& pose);          // canonical skeleton

}  // namespace motus
