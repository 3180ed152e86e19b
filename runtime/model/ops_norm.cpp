#include <algorithm>

#include "runtime/model/kernel_table.h"
#include "runtime/model/ops.h"

namespace motus::ops {

namespace {
constexpr int kRowTile = 16;
}  // namespace

void layer_norm(OpContext& ctx, const float* x, int rows, int C, const float* g, const float* b, float eps, float* y) {
  const int tiles = (rows + kRowTile - 1) / kRowTile;
  const auto rows_kernel = kernels().layer_norm_rows;
  ctx.pool.parallel_for(tiles, [&](int t0, int t1, int) {
    const int r0 = t0 * kRowTile, r1 = std::min(rows, t1 * kRowTile);
    rows_kernel(x + static_cast<long>(r0) * C, r1 - r0, C, g, b, eps, y + static_cast<long>(r0) * C);
  });
}

}  // namespace motus::ops
