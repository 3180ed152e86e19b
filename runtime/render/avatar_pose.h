// Drives an avatar with a canonical Pose. Each humanoid node takes the canonical bone's world
// rotation relative to the T-pose (a world-space delta), so avatars whose rest bones are not
// identity-rotated, that lack optional bones (UpperChest, toes) or that face -Z still follow.
// Non-humanoid nodes (hair, accessories) keep their rest pose relative to their parent.
#pragma once
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/render/avatar.h"

namespace motus::render {

struct PosedAvatar {
  std::vector<glm::mat4> node_world;                // motus space
  std::vector<std::vector<glm::mat4>> skin_matrices;  // per skin: joint world * inverse bind
  std::vector<glm::vec3> bone_positions;            // canonical bone positions (world), for the camera/shadow
};

// With a face whose avatar turns eye bones for its look (Avatar::LookAt::Bone), the eyes turn
// about the head's axes by the avatar's range maps.
void pose_avatar(const Avatar& avatar, const Pose& pose, PosedAvatar& out, const FaceWeights* face = nullptr);
// The avatar in its rest pose (the canonical T-pose at the rest root position).
Pose rest_pose();

// Skinned vertex positions of one mesh, computed on the CPU (tests, bounds). The GPU path
// uses the same formula in the vertex shader.
std::vector<glm::vec3> skin_vertices(const Avatar& avatar, int mesh, const PosedAvatar& posed);

}  // namespace motus::render
