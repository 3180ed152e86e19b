#include "runtime/render/avatar_pose.h"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/matrix_decompose.hpp>

#include "runtime/motion/fk.h"

namespace motus::render {
namespace {

glm::mat4 trs(const AvatarNode& n) {
  return glm::translate(glm::mat4(1.0f), n.translation) * glm::mat4_cast(n.rotation) *
         glm::scale(glm::mat4(1.0f), n.scale);
}

}  // namespace

Pose rest_pose() {
  const Skeleton& skel = canonical_skeleton();
  Pose p;
  p.root_position = skel.bones[0].offset;
  p.rotations.assign(skel.size(), glm::quat(1, 0, 0, 0));
  return p;
}

void pose_avatar(const Avatar& avatar, const Pose& pose, PosedAvatar& out, const FaceWeights* face) {
  const Skeleton& skel = canonical_skeleton();
  const size_t n = avatar.nodes.size();
  const glm::mat4 orient = glm::mat4_cast(avatar.orientation);

  // Rest world transforms in motus space.
  std::vector<glm::mat4> rest(n);
  for (size_t i = 0; i < n; ++i) {
    const AvatarNode& node = avatar.nodes[i];
    rest[i] = (node.parent < 0 ? orient : rest[node.parent]) * trs(node);
  }

  std::vector<GlobalTransform> canon = forward_kinematics(skel, pose.root_position, pose.rotations.data());
  std::vector<int> bone_of_node(n, -1);
  for (int b = 0; b < kCanonicalBones; ++b)
    if (avatar.humanoid[b] >= 0) bone_of_node[avatar.humanoid[b]] = b;

  // The root moves by the canonical displacement scaled to the avatar's leg length.
  float scale = 1.0f;
  glm::vec3 hips_rest(0.0f);
  if (avatar.humanoid[0] >= 0) {
    hips_rest = glm::vec3(rest[avatar.humanoid[0]][3]);
    if (hips_rest.y > 0.05f) scale = hips_rest.y / skel.bones[0].offset.y;
  }
  const glm::vec3 root_delta = (pose.root_position - skel.bones[0].offset) * scale;

  out.node_world.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const AvatarNode& node = avatar.nodes[i];
    const glm::mat4 parent = node.parent < 0 ? orient : out.node_world[node.parent];
    const int b = bone_of_node[i];
    if (b < 0) {
      out.node_world[i] = parent * trs(node);
      const int eye = static_cast<int>(i) == avatar.eye_nodes[0] ? 0 : static_cast<int>(i) == avatar.eye_nodes[1] ? 1 : -1;
      if (eye >= 0 && face && face->valid && avatar.look_at == Avatar::LookAt::Bone) {
        // The look turns the eye about the head's own up and side (the head's turn from rest, D).
        float yaw = 0, pitch = 0;
        eye_angles(*face, eye == 0, avatar.look_ranges, yaw, pitch);
        const glm::quat d = canon[bone_index("Head")].rotation;
        const glm::quat g = glm::angleAxis(glm::radians(yaw), glm::vec3(0, 1, 0)) * glm::angleAxis(glm::radians(-pitch), glm::vec3(1, 0, 0));
        const glm::vec3 at(out.node_world[i][3]);
        glm::mat4 m = out.node_world[i];
        m[3] = glm::vec4(0, 0, 0, 1);
        out.node_world[i] = glm::translate(glm::mat4(1.0f), at) * glm::mat4_cast(d * g * glm::inverse(d)) * m;
      }
      continue;
    }
    glm::vec3 s(1.0f), t(0.0f), skew(0.0f);
    glm::vec4 persp(0.0f);
    glm::quat rest_rot;
    glm::decompose(rest[i], s, rest_rot, t, skew, persp);
    glm::vec3 pos = b == 0 ? hips_rest + root_delta : glm::vec3(parent * glm::vec4(node.translation, 1.0f));
    glm::quat rot = canon[b].rotation * rest_rot;
    out.node_world[i] = glm::translate(glm::mat4(1.0f), pos) * glm::mat4_cast(rot) * glm::scale(glm::mat4(1.0f), s);
  }

  out.skin_matrices.resize(avatar.skins.size());
  for (size_t k = 0; k < avatar.skins.size(); ++k) {
    const AvatarSkin& skin = avatar.skins[k];
    auto& m = out.skin_matrices[k];
    m.resize(skin.joints.size());
    for (size_t j = 0; j < skin.joints.size(); ++j) m[j] = out.node_world[skin.joints[j]] * skin.inverse_bind[j];
  }

  // Bone positions on the avatar (canonical FK where the avatar lacks the bone).
  out.bone_positions.resize(kCanonicalBones);
  for (int b = 0; b < kCanonicalBones; ++b) {
    const int node = avatar.humanoid[b];
    out.bone_positions[b] = node >= 0 ? glm::vec3(out.node_world[node][3])
                                      : hips_rest + (canon[b].position - skel.bones[0].offset) * scale;
  }
}

std::vector<glm::vec3> skin_vertices(const Avatar& avatar, int mesh, const PosedAvatar& posed) {
  const AvatarMesh& m = avatar.meshes[mesh];
  std::vector<glm::vec3> out(m.vertices.size());
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    const AvatarVertex& v = m.vertices[i];
    glm::mat4 skin(0.0f);
    if (m.skin >= 0) {
      const auto& mats = posed.skin_matrices[m.skin];
      for (int k = 0; k < 4; ++k)
        if (v.weights[k] != 0.0f) skin += v.weights[k] * mats[v.joints[k]];
    } else {
      skin = m.node >= 0 ? posed.node_world[m.node] : glm::mat4_cast(avatar.orientation);
    }
    out[i] = glm::vec3(skin * glm::vec4(v.position, 1.0f));
  }
  return out;
}

}  // namespace motus::render
