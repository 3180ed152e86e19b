#include "runtime/stream/blend.h"

#include <algorithm>

namespace motus {

glm::quat nlerp_shortest(const glm::quat& a, const glm::quat& b, float w) {
  const float d = glm::dot(a, b);
  const glm::quat bb = d < 0.0f ? -b : b;
  glm::quat q = a * (1.0f - w) + bb * w;
  const float n = glm::length(q);
  return n > 1e-12f ? q / n : a;
}

void blend_poses_into(const Pose& a, const Pose& b, double w, Pose& out) {
  const float wf = static_cast<float>(std::clamp(w, 0.0, 1.0));
  out.root_position = a.root_position * (1.0f - wf) + b.root_position * wf;
  const size_t n = std::min(a.rotations.size(), b.rotations.size());
  out.rotations.resize(n);
  for (size_t i = 0; i < n; ++i) out.rotations[i] = nlerp_shortest(a.rotations[i], b.rotations[i], wf);
}

Pose blend_poses(const Pose& a, const Pose& b, double w) {
  Pose out;
  blend_poses_into(a, b, w, out);
  return out;
}

double smoothstep01(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace motus
