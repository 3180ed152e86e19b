#include "runtime/render/avatar_retarget.h"

#include "runtime/motion/retarget_solver.h"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtx/matrix_decompose.hpp>

#include "runtime/error.h"
#include "runtime/motion/skeleton.h"

namespace motus::render {
namespace {

struct Rigid {
  glm::quat rotation{1, 0, 0, 0};
  glm::vec3 position{0.0f};
};

// Rest world transforms of every node in motus space, scale dropped from the rotation (the
// positions already carry it).
std::vector<Rigid> rest_world(const Avatar& avatar) {
  const size_t n = avatar.nodes.size();
  std::vector<glm::mat4> m(n);
  std::vector<Rigid> out(n);
  const glm::mat4 orient = glm::mat4_cast(avatar.orientation);
  for (size_t i = 0; i < n; ++i) {
    const AvatarNode& node = avatar.nodes[i];
    const glm::mat4 local = glm::translate(glm::mat4(1.0f), node.translation) * glm::mat4_cast(node.rotation) *
                            glm::scale(glm::mat4(1.0f), node.scale);
    m[i] = (node.parent < 0 ? orient : m[node.parent]) * local;
    glm::vec3 s(1.0f), t(0.0f), skew(0.0f);
    glm::vec4 persp(0.0f);
    glm::quat r(1, 0, 0, 0);
    glm::decompose(m[i], s, r, t, skew, persp);
    out[i] = {glm::normalize(r), t};
  }
  return out;
}

// For each canonical bone, the index of the retarget bone standing for it: itself when the
// avatar has it, else its nearest present ancestor (Hips always is).
std::vector<int> standing_bone(const RetargetSkeleton& skel) {
  const Skeleton& canon = canonical_skeleton();
  std::vector<int> out(canon.size(), -1);
  for (int b = 0; b < canon.size(); ++b) {
    const int own = skel.find(canon.bones[b].name);
    out[b] = own >= 0 ? own : (canon.bones[b].parent >= 0 ? out[canon.bones[b].parent] : 0);
  }
  return out;
}

}  // namespace

RetargetSkeleton retarget_skeleton(const Avatar& avatar) {
  const Skeleton& canon = canonical_skeleton();
  if (avatar.humanoid[0] < 0) throw InputError(avatar.name.empty() ? "avatar" : avatar.name, "has no Hips bone to retarget onto");
  const std::vector<Rigid> world = rest_world(avatar);
  RetargetSkeleton skel;
  skel.orientation = avatar.orientation;
  std::vector<int> index_of(canon.size(), -1);  // canonical bone -> retarget bone
  std::vector<int> node_of;                     // retarget bone -> avatar node
  for (int b = 0; b < canon.size(); ++b) {
    const int node = avatar.humanoid[b];
    if (node < 0) continue;
    int anc = canon.bones[b].parent;
    while (anc >= 0 && index_of[anc] < 0) anc = canon.bones[anc].parent;
    if (b != 0 && anc < 0) continue;  // cannot happen for Hips-rooted canonical bones
    RetargetBone rb;
    rb.name = canon.bones[b].name;
    const Rigid& w = world[node];
    if (b == 0) {
      rb.parent = -1;
      rb.rest_translation = w.position;
      rb.rest_rotation = w.rotation;
    } else {
      rb.parent = index_of[anc];
      const Rigid& p = world[node_of[rb.parent]];
      const glm::quat inv = glm::inverse(p.rotation);
      rb.rest_translation = inv * (w.position - p.position);
      rb.rest_rotation = glm::normalize(inv * w.rotation);
    }
    index_of[b] = skel.size();
    node_of.push_back(node);
    skel.bones.push_back(std::move(rb));
  }
  // Eyes that turn for the look, stored relative to the Head like the bones above.
  const int head = avatar.humanoid[bone_index("Head")];
  if (avatar.look_at == Avatar::LookAt::Bone && head >= 0 && avatar.eye_nodes[0] >= 0 && avatar.eye_nodes[1] >= 0) {
    const Rigid& h = world[head];
    const glm::quat inv = glm::inverse(h.rotation);
    skel.eyes.present = true;
    skel.eyes.head_rest_world = h.rotation;
    skel.eyes.ranges = avatar.look_ranges;
    for (int e = 0; e < 2; ++e) {
      const Rigid& w = world[avatar.eye_nodes[e]];
      RetargetBone& rb = skel.eyes.bones[e];
      rb.name = e == 0 ? "LeftEye" : "RightEye";
      rb.parent = skel.find("Head");
      rb.rest_translation = inv * (w.position - h.position);
      rb.rest_rotation = glm::normalize(inv * w.rotation);
    }
  }
  return skel;
}

Pose canonical_pose_for(const RetargetSkeleton& skel, const RetargetPose& solved) {
  const Skeleton& canon = canonical_skeleton();
  const std::vector<AvatarGlobal> rest = avatar_fk(skel, glm::vec3(0.0f), nullptr);
  const std::vector<AvatarGlobal> now = avatar_fk(skel, solved.root_position, solved.local_rotations.data());
  const std::vector<int> stand = standing_bone(skel);

  // World rotation of each bone relative to its rest = the canonical bone's world rotation
  // (canonical rest rotations are identity). Absent bones take their stand-in's, so their
  // local rotation is identity.
  std::vector<glm::quat> delta(canon.size());
  for (int b = 0; b < canon.size(); ++b) {
    const int r = stand[b];
    delta[b] = glm::normalize(now[r].rotation * glm::inverse(rest[r].rotation));
  }
  Pose pose;
  pose.rotations.resize(canon.size());
  for (int b = 0; b < canon.size(); ++b) {
    const int parent = canon.bones[b].parent;
    pose.rotations[b] = parent < 0 ? delta[b] : glm::normalize(glm::inverse(delta[parent]) * delta[b]);
  }
  // pose_avatar puts the Hips at hips_rest + (root - canonical hips offset) * scale.
  const glm::vec3 c0 = canon.bones[0].offset;
  const glm::vec3 hips_rest = rest[0].position;
  const float scale = hips_rest.y > 0.05f ? hips_rest.y / c0.y : 1.0f;
  pose.root_position = c0 + (solved.root_position - hips_rest) / scale;
  return pose;
}

void fit_clip_to_avatar(MotionClip& clip, const RetargetSkeleton& skel) {
  Retargeter solver(skel);
  for (int f = 0; f < clip.frames(); ++f) clip.set_pose(f, canonical_pose_for(skel, solver.solve(clip.pose(f))));
}

}  // namespace motus::render
