#include "runtime/render/avatar_face.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace motus::render {

namespace {

bool is_mouth(int preset) { return preset <= static_cast<int>(FacePreset::O); }
bool is_blink(int preset) { return preset == static_cast<int>(FacePreset::Blink); }

}  // namespace

void face_morph_weights(const Avatar& avatar, const FaceWeights& face, std::vector<std::vector<float>>& out) {
  out.resize(avatar.meshes.size());
  for (size_t m = 0; m < avatar.meshes.size(); ++m) out[m].assign(avatar.meshes[m].morphs.size(), 0.0f);
  if (!face.valid) return;
  std::array<float, kFacePresets> w{};
  for (int p = 0; p < kFacePresets; ++p) {
    const float v = std::clamp(face.w[p], 0.0f, 1.0f);
    w[p] = avatar.expressions[p].binary ? (v >= 0.5f ? 1.0f : 0.0f) : v;
  }
  // The strongest override wins (block: all of it as soon as the preset shows at all).
  float block_blink = 0, block_mouth = 0;
  for (int p = 0; p < kFacePresets; ++p) {
    const AvatarExpression& e = avatar.expressions[p];
    if (w[p] <= 0) continue;
    auto amount = [&](AvatarExpression::Override o) {
      return o == AvatarExpression::Override::Block ? 1.0f : o == AvatarExpression::Override::Blend ? w[p] : 0.0f;
    };
    if (!is_blink(p)) block_blink = std::max(block_blink, amount(e.blink));
    if (!is_mouth(p)) block_mouth = std::max(block_mouth, amount(e.mouth));
  }
  for (int p = 0; p < kFacePresets; ++p) {
    float v = w[p];
    if (is_blink(p)) v *= 1.0f - block_blink;
    if (is_mouth(p)) v *= 1.0f - block_mouth;
    if (v <= 0) continue;
    for (const AvatarExpression::Bind& b : avatar.expressions[p].binds)
      if (b.mesh >= 0 && b.mesh < static_cast<int>(out.size()) && b.morph >= 0 &&
          b.morph < static_cast<int>(out[b.mesh].size()))
        out[b.mesh][b.morph] += v * b.weight;
  }
  // The look, on an avatar whose eyes follow it by expressions (eye bones turn in avatar_pose).
  if (avatar.look_at == Avatar::LookAt::Expression) {
    const std::array<float, kLookDirs> look = look_weights(face, avatar.look_ranges);
    for (int d = 0; d < kLookDirs; ++d) {
      const float v = look[static_cast<size_t>(d)] * (1.0f - w[static_cast<int>(FacePreset::Blink)]);  // shut lids hide it
      if (v <= 0) continue;
      for (const AvatarExpression::Bind& b : avatar.look[static_cast<size_t>(d)].binds)
        if (b.mesh >= 0 && b.mesh < static_cast<int>(out.size()) && b.morph >= 0 &&
            b.morph < static_cast<int>(out[b.mesh].size()))
          out[b.mesh][b.morph] += v * b.weight;
    }
  }
  for (auto& mesh : out)
    for (float& x : mesh) x = std::clamp(x, 0.0f, 1.0f);
}

void apply_morphs(const AvatarMesh& mesh, const std::vector<float>& weights, std::vector<AvatarVertex>& out) {
  out = mesh.vertices;
  bool moved_normals = false;
  for (size_t k = 0; k < mesh.morphs.size() && k < weights.size(); ++k) {
    const float w = weights[k];
    if (w == 0.0f) continue;
    const AvatarMorph& t = mesh.morphs[k];
    for (size_t i = 0; i < t.vertices.size(); ++i) {
      AvatarVertex& v = out[t.vertices[i]];
      v.position += w * t.position[i];
      if (!t.normal.empty()) v.normal += w * t.normal[i];
    }
    moved_normals |= !t.normal.empty();
  }
  if (moved_normals)
    for (AvatarVertex& v : out) {
      const float l = glm::length(v.normal);
      if (l > 1e-12f) v.normal /= l;
    }
}

}  // namespace motus::render

namespace motus::render {

bool Avatar::has_face() const {
  for (const AvatarExpression& e : expressions)
    if (!e.binds.empty()) return true;
  for (const AvatarExpression& e : look)
    if (!e.binds.empty()) return true;
  return false;
}

}  // namespace motus::render
