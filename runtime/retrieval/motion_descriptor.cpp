#include "runtime/retrieval/motion_descriptor.h"

#include "runtime/motion/skeleton.h"

namespace motus {

namespace {
// The eval bones and every bone above them (Hips, spine, chest, shoulders, arms): FK on these
// alone is a fifth of the skeleton's cost, and a live query pays it every window.
const std::vector<int>& bones_needed() {
  static const std::vector<int> need = [] {
    const Skeleton& s = canonical_skeleton();
    std::vector<char> mark(s.size(), 0);
    for (const char* b : kEvalBones)
      for (int j = bone_index(b); j >= 0; j = s.bones[j].parent) mark[j] = 1;
    std::vector<int> v;
    for (int j = 0; j < s.size(); ++j)
      if (mark[j]) v.push_back(j);
    return v;
  }();
  return need;
}

const std::array<int, kEvalJoints>& eval_bone_indices() {
  static const std::array<int, kEvalJoints> idx = [] {
    std::array<int, kEvalJoints> a{};
    for (int i = 0; i < kEvalJoints; ++i) a[i] = bone_index(kEvalBones[i]);
    return a;
  }();
  return idx;
}
}  // namespace

std::vector<float> eval_positions(const float* rep, int frames) {
  const Skeleton& skel = canonical_skeleton();
  const RepLayout& L = rep_layout();
  const auto& idx = eval_bone_indices();
  const std::vector<int>& need = bones_needed();
  std::vector<float> out(static_cast<size_t>(frames) * kEvalJoints * 3);
  std::vector<glm::quat> rot(kCanonicalBones);
  std::vector<glm::vec3> pos(kCanonicalBones);
  for (int t = 0; t < frames; ++t) {
    const float* row = rep + static_cast<size_t>(t) * kRepDim;
    // forward_kinematics (fk.h) over the needed bones only, in the same float operations.
    for (int j : need) {
      const glm::quat local = quat_from_6d(row + L.rot6d[j]);
      const int p = skel.bones[j].parent;
      if (p < 0) {
        rot[j] = local;
        pos[j] = glm::vec3(0.0f, row[3], 0.0f);
      } else {
        rot[j] = rot[p] * local;
        pos[j] = pos[p] + rot[p] * skel.bones[j].offset;
      }
    }
    float* o = out.data() + static_cast<size_t>(t) * kEvalJoints * 3;
    for (int j = 0; j < kEvalJoints; ++j) {
      const glm::vec3 q = pos[idx[j]] - pos[0];
      o[3 * j] = q.x, o[3 * j + 1] = q.y, o[3 * j + 2] = q.z;
    }
  }
  return out;
}

std::vector<float> motion_descriptors(const float* rep, int frames, double fps) {
  constexpr int P = 3 * kEvalJoints;
  const std::vector<float> pos = eval_positions(rep, frames);
  std::vector<float> out(static_cast<size_t>(frames) * kMotionDescriptorDim);
  for (int t = 0; t < frames; ++t) {
    float* o = out.data() + static_cast<size_t>(t) * kMotionDescriptorDim;
    const float* p = pos.data() + static_cast<size_t>(t) * P;
    const int tv = t == 0 ? std::min(1, frames - 1) : t;
    const float* a = pos.data() + static_cast<size_t>(tv) * P;
    const float* b = pos.data() + static_cast<size_t>(tv > 0 ? tv - 1 : 0) * P;
    for (int c = 0; c < P; ++c) {
      o[c] = p[c];
      o[P + c] = static_cast<float>((a[c] - b[c]) * fps);
    }
  }
  return out;
}

}  // namespace motus
