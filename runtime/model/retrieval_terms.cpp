#include "runtime/model/retrieval_terms.h"

#include <algorithm>
#include <cmath>

namespace motus {

void retrieval_inpaint(float* x, const float* ref, const float* mask, const float* eps, long n, double ab, float w) {
  const float sab = static_cast<float>(std::sqrt(ab)), s1ab = static_cast<float>(std::sqrt(1 - ab));
  for (long i = 0; i < n; ++i)
    if (mask[i] != 0.0f) x[i] += w * (sab * ref[i] + s1ab * eps[i] - x[i]);
}

void retrieval_init(float* x, const float* ref, long n, double ab) {
  const float sab = static_cast<float>(std::sqrt(ab)), s1ab = static_cast<float>(std::sqrt(1 - ab));
  for (long i = 0; i < n; ++i) x[i] = sab * ref[i] + s1ab * x[i];
}

void retrieval_guide(float* x0, const float* ref, const float* mask, long n, float w) {
  for (long i = 0; i < n; ++i)
    if (mask[i] != 0.0f) x0[i] += w * (ref[i] - x0[i]);
}

float retrieval_guide_weight(float strength, int k, int count) {
  return strength * static_cast<float>(count - k) / static_cast<float>(std::max(count, 1));
}

int retrieval_init_step(float strength, int count) {
  return std::clamp(static_cast<int>(std::lround(strength * (count - 1))), 0, count - 1);
}

}  // namespace motus
