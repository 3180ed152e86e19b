// Work split: tasks are (block of kRowBlock rows) x (one panel), a grid fixed by the shape,
// never by the thread count. The bf16 path converts its row block to bf16 pairs in the
// worker's scratch first (1/64 of the block's arithmetic per panel).
#include "runtime/model/packed_linear.h"

#include <cblas.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "runtime/error.h"
#include "runtime/model/kernel_table.h"

namespace motus::ops {

namespace {
uint16_t to_bf16(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  u += 0x7FFFu + ((u >> 16) & 1u);  // round to nearest even (weights are finite)
  return static_cast<uint16_t>(u >> 16);
}
}  // namespace

PackedLinear::PackedLinear(std::initializer_list<LinearW> layers) : parts(layers) {
  if (parts.empty()) throw RuntimeError("PackedLinear: no layers");
  in = parts[0].in;
  for (const LinearW& l : parts) {
    if (l.in != in) throw RuntimeError("PackedLinear: fused layers must share their input width");
    out += l.out;
  }
  const int P = panel_count();
  bias.assign(static_cast<size_t>(P) * kPanel, 0.0f);
  int col = 0;
  for (const LinearW& l : parts) {
    if (l.b) std::copy(l.b, l.b + l.out, bias.begin() + col);
    col += l.out;
  }
  if (!kernels().gemm_f32_rows) return;  // the portable path multiplies the original layers
  panels.assign(static_cast<size_t>(P) * in * kPanel, 0.0f);
  col = 0;
  for (const LinearW& l : parts) {
    for (int n = 0; n < l.out; ++n) {
      const int c = col + n, p = c / kPanel, j = c % kPanel;
      for (int k = 0; k < in; ++k) panels[(static_cast<size_t>(p) * in + k) * kPanel + j] = l.w[static_cast<long>(n) * in + k];
    }
    col += l.out;
  }
}

void PackedLinear::pack_bf16() {
  if (!panels_bf16.empty() || !kernels().gemm_bf16_rows) return;
  const int P = panel_count(), K2 = pairs();
  panels_bf16.assign(static_cast<size_t>(P) * K2 * kPanel * 2, 0);
  int col = 0;
  for (const LinearW& l : parts) {
    for (int n = 0; n < l.out; ++n) {
      const int c = col + n, p = c / kPanel, j = c % kPanel;
      for (int k = 0; k < in; ++k)
        panels_bf16[((static_cast<size_t>(p) * K2 + k / 2) * kPanel + j) * 2 + (k & 1)] =
            to_bf16(l.w[static_cast<long>(n) * in + k]);
    }
    col += l.out;
  }
}

long linear_scratch_floats(int max_in) {
  const long K2 = ((max_in + 1) / 2 + 15) / 16 * 16;
  return static_cast<long>(kRowBlock) * (2 * K2 + 16) + kAmxRows * kPanel + 64;
}

void linear(OpContext& ctx, const PackedLinear& l, const float* x, int M, int ldx, float* y, int ldy, const float* r,
            int ldr, Epilogue ep, Precision p) {
  if (M <= 0) return;
  if (ctx.trace) {
    OpRecord rec;
    rec.M = M, rec.K = l.in, rec.N = l.out;
    ctx.trace->push_back(rec);
  }
  if (p == Precision::bf16 && l.panels_bf16.empty())
    throw RuntimeError("linear: bf16 requested but the weights are not packed for it (CPU without AVX512_BF16?)");
  if (l.panels.empty()) {
    // Portable path: one OpenBLAS call per part (fixed column tiles inside), then the epilogue.
    if (r && r != y)
      for (int i = 0; i < M; ++i) std::memcpy(y + static_cast<long>(i) * ldy, r + static_cast<long>(i) * ldr, sizeof(float) * l.out);
    int col = 0;
    for (const LinearW& part : l.parts) {
      linear(ctx, x, M, l.in, ldx, part.w, part.b, part.out, y + col, ldy, r != nullptr);
      col += part.out;
    }
    if (ep == Epilogue::gelu) {
      if (ldy != l.out) throw RuntimeError("linear: fused GELU needs a contiguous output");
      gelu(ctx, y, static_cast<long>(M) * l.out);
    }
    return;
  }
  const int P = l.panel_count();
  auto epi = [&](int m0, int pn) {
    avx512::Epi e;
    e.bias = l.bias.data() + static_cast<long>(pn) * kPanel;
    e.r = r ? r + static_cast<long>(m0) * ldr + pn * kPanel : nullptr;
    e.ldr = ldr;
    e.y = y + static_cast<long>(m0) * ldy + pn * kPanel;
    e.ldy = ldy;
    e.cols = std::min(kPanel, l.out - pn * kPanel);
    e.gelu = ep == Epilogue::gelu;
    return e;
  };
  const KernelTable& kt = kernels();
  if (p == Precision::bf16 && kt.amx_enable && kt.amx_enable()) {
    // AMX: a task is 32 rows across every panel, so each row block is converted to bf16 once.
    const int K2 = l.pairs(), RB = (M + kAmxRows - 1) / kAmxRows;
    ctx.pool.parallel_for(RB, [&](int t0, int t1, int worker) {
      Arena& s = ctx.scratch[worker];
      const size_t mark = s.mark();
      // Activations as hi + lo bf16 (two tile products): weights are the only bf16 rounding left,
      // which took the sampled motion's max joint angle difference from ~1.1 to ~0.7 degrees.
      const long lda = 2 * K2 + 16;  // rows not a multiple of 4 KiB apart
      uint32_t* a = s.alloc<uint32_t>(static_cast<size_t>(kAmxRows) * lda);
      float* cbuf = s.alloc<float>(static_cast<size_t>(kAmxRows) * kPanel);
      for (int t = t0; t < t1; ++t) {
        const int m0 = t * kAmxRows, rows = std::min(kAmxRows, M - m0);
        kt.to_bf16_split(x + static_cast<long>(m0) * ldx, ldx, rows, l.in, a, lda, K2, kAmxRows);
        for (int pn = 0; pn < P; ++pn)
          kt.gemm_amx_block(a, lda, rows, l.panels_bf16.data() + static_cast<long>(pn) * K2 * kPanel * 2, K2, cbuf,
                            epi(m0, pn));
      }
      s.rewind(mark);
    });
    return;
  }
  const int RB = (M + kRowBlock - 1) / kRowBlock;
  ctx.pool.parallel_for(RB * P, [&](int t0, int t1, int worker) {
    for (int t = t0; t < t1; ++t) {
      const int rb = t / P, pn = t % P, m0 = rb * kRowBlock, rows = std::min(kRowBlock, M - m0);
      const avx512::Epi e = epi(m0, pn);
      if (p == Precision::fp32) {
        const float* panel = l.panels.data() + static_cast<long>(pn) * l.in * kPanel;
        kt.gemm_f32_rows(x + static_cast<long>(m0) * ldx, ldx, rows, panel, l.in, e);
      } else {
        Arena& s = ctx.scratch[worker];
        const size_t mark = s.mark();
        const int K2 = l.pairs();
        const long lda = K2 + 16;
        uint32_t* a = s.alloc<uint32_t>(static_cast<size_t>(rows) * lda);
        kt.to_bf16_pairs(x + static_cast<long>(m0) * ldx, ldx, rows, l.in, a, lda, K2, rows);
        kt.gemm_bf16_rows(a, lda, rows, l.panels_bf16.data() + static_cast<long>(pn) * K2 * kPanel * 2, K2, e);
        s.rewind(mark);
      }
    }
  });
}

}  // namespace motus::ops
