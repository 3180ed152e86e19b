// Face presets -> morph target weights -> vertices, on the CPU: a face mesh is small (hundreds to
// a few thousand vertices) and changes only while the face moves, so the renderer re-uploads just
// the meshes whose weights changed instead of carrying every target to the GPU.
#pragma once
#include <vector>

#include "runtime/motion/face_weights.h"
#include "runtime/render/avatar.h"

namespace motus::render {

// Every mesh's morph target weights for `face` (out[mesh][morph], in 0..1), by the VRM rules:
// binary presets snap at 0.5; a preset that blocks (or blends) blinking or the mouth zeroes (or
// scales by 1 - its weight) the blink and the five vowels; binds add up and clamp to 0..1.
void face_morph_weights(const Avatar& avatar, const FaceWeights& face, std::vector<std::vector<float>>& out);

// `mesh`'s vertices with its morph targets applied at `weights` (normals renormalised), into
// `out` (resized to the mesh).
void apply_morphs(const AvatarMesh& mesh, const std::vector<float>& weights, std::vector<AvatarVertex>& out);

}  // namespace motus::render
