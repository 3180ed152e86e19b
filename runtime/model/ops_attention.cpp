// Attention split over (sequence, head) pairs: each task runs two serial sgemms (scores and
// the weighted sum) with a softmax between, in the worker's own scratch.
#include <cblas.h>

#include <algorithm>
#include <cmath>

#include "runtime/model/cpu_features.h"
#include "runtime/model/kernels_avx2.h"
#include "runtime/model/kernels_avx512.h"
#include "runtime/model/ops.h"
#include "runtime/model/target_clones.h"
#include "runtime/model/vec_math.h"

namespace motus::ops {

namespace {
MOTUS_CLONED_FN(void, softmax_rows, (float* s, int rows, int cols), (s, rows, cols)) {
  for (int r = 0; r < rows; ++r) {
    float* row = s + static_cast<long>(r) * cols;
    float m = row[0];
    for (int c = 1; c < cols; ++c) m = row[c] > m ? row[c] : m;
    float sum = 0;
    for (int c = 0; c < cols; ++c) {
      row[c] = fast_exp(row[c] - m);
      sum += row[c];
    }
    const float inv = 1.0f / sum;
    for (int c = 0; c < cols; ++c) row[c] *= inv;
  }
}
}  // namespace

long attention_scratch_floats(int Lq, int Lk) {
  return std::max({static_cast<long>(Lq) * Lk, avx512::attention_head_scratch_floats(Lk, 64),
                   avx2::attention_head_scratch_floats(Lk, 64)});
}

void attention(OpContext& ctx, int B, int H, int dh, const float* q, int Lq, int ldq, const float* k, const float* v,
               int Lk, int ldk, int ldv, float* out, int ldo) {
  if (ctx.trace) {
    OpRecord rec;
    rec.attention = true;
    rec.B = B, rec.H = H, rec.dh = dh, rec.Lq = Lq, rec.Lk = Lk;
    ctx.trace->push_back(rec);
  }
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  const KernelIsa isa = kernel_isa();
  if (isa != KernelIsa::generic && dh <= 64) {
    const bool wide = isa == KernelIsa::avx512;
    ctx.pool.parallel_for(B * H, [&](int t0, int t1, int worker) {
      Arena& scratch = ctx.scratch[worker];
      const size_t mark = scratch.mark();
      float* s = scratch.alloc<float>(wide ? avx512::attention_head_scratch_floats(Lk, dh)
                                           : avx2::attention_head_scratch_floats(Lk, dh));
      auto head = wide ? avx512::attention_head : avx2::attention_head;
      for (int t = t0; t < t1; ++t) {
        const int b = t / H, h = t % H;
        head(q + static_cast<long>(b) * Lq * ldq + h * dh, ldq, Lq,
                               k + static_cast<long>(b) * Lk * ldk + h * dh, ldk,
                               v + static_cast<long>(b) * Lk * ldv + h * dh, ldv, Lk, dh, scale,
                               out + static_cast<long>(b) * Lq * ldo + h * dh, ldo, s);
      }
      scratch.rewind(mark);
    });
    return;
  }
  ctx.pool.parallel_for(B * H, [&](int t0, int t1, int worker) {
    Arena& scratch = ctx.scratch[worker];
    const size_t mark = scratch.mark();
    float* s = scratch.alloc<float>(attention_scratch_floats(Lq, Lk));
    for (int t = t0; t < t1; ++t) {
      const int b = t / H, h = t % H;
      const float* qb = q + static_cast<long>(b) * Lq * ldq + h * dh;
      const float* kb = k + static_cast<long>(b) * Lk * ldk + h * dh;
      const float* vb = v + static_cast<long>(b) * Lk * ldv + h * dh;
      float* ob = out + static_cast<long>(b) * Lq * ldo + h * dh;
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, Lq, Lk, dh, scale, qb, ldq, kb, ldk, 0.0f, s, Lk);
      softmax_rows(s, Lq, Lk);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, Lq, dh, Lk, 1.0f, s, Lk, vb, ldv, 0.0f, ob, ldo);
    }
    scratch.rewind(mark);
  });
}

}  // namespace motus::ops
