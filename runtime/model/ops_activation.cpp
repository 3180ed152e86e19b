#include <algorithm>
#include <cmath>

#include "runtime/model/kernel_table.h"
#include "runtime/model/ops.h"

namespace motus::ops {

namespace {
constexpr long kChunk = 4096;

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
  const auto f = tanh_approx ? kernels().gelu_tanh : kernels().gelu_erf;
  chunked(ctx, n, [&](long b, long len) { f(x + b, len); });
}

void silu(float* x, long n) {
  for (long i = 0; i < n; ++i) x[i] = x[i] / (1.0f + std::exp(-x[i]));
}

void lerp_rows(float* y, const float* a, const float* g, int rows, int C) {
  for (int r = 0; r < rows; ++r) {
    float* o = y + static_cast<long>(r) * C;
    const float* ar = a + static_cast<long>(r) * C;
    for (int j = 0; j < C; ++j) o[j] += g[j] * (ar[j] - o[j]);
  }
}

}  // namespace motus::ops
