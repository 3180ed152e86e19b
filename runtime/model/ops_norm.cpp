#include <algorithm>
#include <cmath>

#include "runtime/model/cpu_features.h"
#include "runtime/model/kernels_avx2.h"
#include "runtime/model/kernels_avx512.h"
#include "runtime/model/ops.h"
#include "runtime/model/target_clones.h"

namespace motus::ops {

namespace {
constexpr int kRowTile = 16;

MOTUS_CLONED_FN(void, ln_rows, (const float* x, int r0, int r1, int C, const float* g, const float* b, float eps, float* y),
                (x, r0, r1, C, g, b, eps, y)) {
  for (int r = r0; r < r1; ++r) {
    const float* xr = x + static_cast<long>(r) * C;
    float* yr = y + static_cast<long>(r) * C;
    // Two passes (mean, then centred variance) in float, as PyTorch's CPU kernel is accurate
    // to about the same degree; double accumulation would only add cost.
    float s = 0;
    for (int c = 0; c < C; ++c) s += xr[c];
    const float mean = s / C;
    float v = 0;
    for (int c = 0; c < C; ++c) {
      const float d = xr[c] - mean;
      v += d * d;
    }
    const float rstd = 1.0f / std::sqrt(v / C + eps);
    for (int c = 0; c < C; ++c) yr[c] = (xr[c] - mean) * rstd * g[c] + b[c];
  }
}
}  // namespace

void layer_norm(OpContext& ctx, const float* x, int rows, int C, const float* g, const float* b, float eps, float* y) {
  const int tiles = (rows + kRowTile - 1) / kRowTile;
  const KernelIsa isa = kernel_isa();
  ctx.pool.parallel_for(tiles, [&](int t0, int t1, int) {
    if (isa != KernelIsa::generic) {
      const int r0 = t0 * kRowTile, r1 = std::min(rows, t1 * kRowTile);
      (isa == KernelIsa::avx512 ? avx512::layer_norm_rows : avx2::layer_norm_rows)(
          x + static_cast<long>(r0) * C, r1 - r0, C, g, b, eps, y + static_cast<long>(r0) * C);
      return;
    }
    ln_rows(x, t0 * kRowTile, std::min(rows, t1 * kRowTile), C, g, b, eps, y);
  });
}

}  // namespace motus::ops
