#include "runtime/stream/sample_guard.h"

#include <cmath>

namespace motus {

bool samples_clean(const float* x, size_t n) {
  // |x| <= limit is false for NaN too, so one comparison covers both cases.
  bool ok = true;
  for (size_t i = 0; i < n; ++i) ok &= std::fabs(x[i]) <= kMaxSampleMagnitude;
  return ok;
}

bool guard_samples(float* x, size_t n, SampleGuardCounts& counts) {
  bool changed = false;
  for (size_t i = 0; i < n; ++i) {
    const float v = x[i];
    if (std::fabs(v) <= kMaxSampleMagnitude) continue;
    changed = true;
    if (!std::isfinite(v)) {
      x[i] = 0.0f;
      ++counts.nonfinite;
    } else {
      x[i] = v > 0 ? kMaxSampleMagnitude : -kMaxSampleMagnitude;
      ++counts.clipped;
    }
  }
  return changed;
}

}  // namespace motus
