// Attention split over (sequence, head) pairs: each task runs two serial sgemms (scores and
// the weighted sum) with a softmax between, in the worker's own scratch.
#include <cblas.h>

#include <algorithm>
#include <cmath>

#include "runtime/model/kernel_table.h"
#include "runtime/model/kernels_avx2.h"
#include "runtime/model/kernels_avx512.h"
#include "runtime/model/ops.h"

namespace motus::ops {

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
  const KernelTable& kt = kernels();
  if (kt.attention_head && dh <= 64) {
    const auto head = kt.attention_head;
    ctx.pool.parallel_for(B * H, [&](int t0, int t1, int worker) {
      Arena& scratch = ctx.scratch[worker];
      const size_t mark = scratch.mark();
      float* s = scratch.alloc<float>(kt.attention_head_scratch_floats(Lk, dh));
      for (int t = t0; t < t1; ++t) {
        const int b = t / H, h = t % H;
        head(q + static_cast<long>(b) * Lq * ldq + h * dh, ldq, Lq, k + static_cast<long>(b) * Lk * ldk + h * dh, ldk,
             v + static_cast<long>(b) * Lk * ldv + h * dh, ldv, Lk, dh, scale,
             out + static_cast<long>(b) * Lq * ldo + h * dh, ldo, s);
      }
      scratch.rewind(mark);
    });
    return;
  }
  const auto softmax_rows = kt.softmax_rows;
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
