// What the runtime does with samples that no microphone produces: NaN and infinities (a host's
// uninitialised buffer, a decoder bug) become silence, and magnitudes beyond kMaxSampleMagnitude
// (far past full scale, where the features' power spectrum would overflow to infinity) are
// clamped. Both are counted, so the stream goes on and the host can see that it happened.
#pragma once
#include <cstddef>
#include <cstdint>

namespace motus {

constexpr float kMaxSampleMagnitude = 1.0e4f;  // full scale is 1.0

struct SampleGuardCounts {
  uint64_t nonfinite = 0;  // NaN / +-Inf replaced by 0
  uint64_t clipped = 0;    // finite samples clamped to +-kMaxSampleMagnitude
};

// In place over x[0, n). Returns true when it changed anything.
bool guard_samples(float* x, size_t n, SampleGuardCounts& counts);

// True when every sample is finite and within the limit (the common case: no copy needed).
bool samples_clean(const float* x, size_t n);

}  // namespace motus
