#include <algorithm>
#include <cmath>

#include "runtime/model/ops.h"
#include "runtime/model/target_clones.h"
#include "runtime/model/vec_math.h"

namespace motus::ops {

namespace {
constexpr long kChunk = 4096;

MOTUS_CLONED_FN(void, gelu_erf, (float* x, long n), (x, n)) {
  for (long i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + fast_erf(x[i] * 0.70710678118654752f));
}

MOTUS_CLONED_FN(void, gelu_tanh, (float* x, long n), (x, n)) {
  for (long i = 0; i < n; ++i) {
    const float u = 0.7978845608028654f * (x[i] + 0.044715f * x[i] * x[i] * x[i]);
    const float th = 1.0f - 2.0f / (1.0f + fast_exp(2.0f * u));
    x[i] = 0.5f * x[i] * (1.0f + th);
  }
}

template <class F>
void chunked(OpContext& ctx, long n, F&& f) {
  const int tiles = static_cast<int>((n + kChunk - 1) / kChunk);
  ctx.pool.parallel_for(tiles, [&](int t0, int t1, int) {
    const long b = t0 * kChunk, e = std::min(n, t1 * kChunk);
    f(b, e - b);
  });
}
}  // namespace

void gelu(OpContext& ctx, float* x, long n, bool tanh_approx) {
  chunked(ctx, n, [&](long b, long len) { tanh_approx ? gelu_tanh(x + b, len) : gelu_erf(x + b, len); });
}

}  // namespace motus::ops
