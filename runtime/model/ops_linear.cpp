// Linear layers on serial OpenBLAS, split over fixed-width output-column tiles: the tile shape
// (not the thread count) decides every sgemm call, so results are bitwise thread-independent.
// linear_row: one input row, in plain loops, for a layer applied to a single token.
#include <cblas.h>

#include <algorithm>

#include "runtime/model/ops.h"

namespace motus::ops {

namespace {
constexpr int kTileN = 64;
}

void init_blas() { openblas_set_num_threads(1); }

void linear(OpContext& ctx, const float* x, int M, int K, int ldx, const float* w, const float* b, int N, float* y,
            int ldy, bool accumulate) {
  if (M <= 0 || N <= 0) return;
  const int tiles = (N + kTileN - 1) / kTileN;
  ctx.pool.parallel_for(tiles, [&](int t0, int t1, int) {
    const int n0 = t0 * kTileN, n1 = std::min(N, t1 * kTileN);
    // One call per worker range would be faster still, but its shape would depend on the
    // thread count; one call per tile keeps every element's summation order fixed.
    for (int n = n0; n < n1; n += kTileN) {
      const int nn = std::min(kTileN, n1 - n);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, nn, K, 1.0f, x, ldx, w + static_cast<long>(n) * K, K,
                  accumulate ? 1.0f : 0.0f, y + n, ldy);
      if (b)
        for (int i = 0; i < M; ++i) {
          float* row = y + static_cast<long>(i) * ldy + n;
          const float* bb = b + n;
          for (int j = 0; j < nn; ++j) row[j] += bb[j];
        }
    }
  });
}

void linear_row(const float* w, const float* b, int N, int K, const float* x, float* y) {
  for (int j = 0; j < N; ++j) {
    const float* wr = w + static_cast<long>(j) * K;
    float a = b[j];
    for (int i = 0; i < K; ++i) a += wr[i] * x[i];
    y[j] = a;
  }
}

}  // namespace motus::ops
