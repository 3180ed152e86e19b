// A rounding error next to the trunk's work (O(T C k)), so plain loops: along columns, which the
// compiler vectorises, with each element still summing its taps from the bias in tap order.
#include <algorithm>
#include <cstring>

#include "runtime/model/ops.h"

namespace motus::ops {

void conv_time(const float* x, int T, int C, const float* w, const float* b, int k, float* y, Arena& arena) {
  const size_t mark = arena.mark();
  const int h = k / 2;
  // Taps transposed to [q][c], so the inner loop runs along contiguous columns.
  float* wt = arena.alloc<float>(static_cast<size_t>(C) * k);
  for (int c = 0; c < C; ++c)
    for (int q = 0; q < k; ++q) wt[static_cast<long>(q) * C + c] = w[c * k + q];
  for (int f = 0; f < T; ++f) {
    float* acc = y + static_cast<long>(f) * C;
    std::memcpy(acc, b, sizeof(float) * C);
    for (int q = 0; q < k; ++q) {
      const float* xr = x + static_cast<long>(std::clamp(f + q - h, 0, T - 1)) * C;
      const float* wq = wt + static_cast<long>(q) * C;
      for (int c = 0; c < C; ++c) acc[c] += wq[c] * xr[c];
    }
  }
  arena.rewind(mark);
}

}  // namespace motus::ops
