// AVX2 + FMA micro-kernels (16 ymm registers). GEMM: the 64-column panels of PackedLinear are
// taken 16 columns at a time, 6 rows x 2 ymm of accumulators per tile (12 registers, the rest
// for the two panel loads and the broadcast); every output element is one fixed chain of FMAs
// over k, so results do not depend on how rows and panels are split over threads.
// Attention: one head per call, K transposed once, 6 query rows of scores at a time, softmax in
// base 2, the normalisation folded into the output scaling.
#include "runtime/model/kernels_avx2.h"

#include "runtime/model/kernel_table.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#define MOTUS_AVX2 __attribute__((target("avx2,fma")))

namespace motus::ops::avx2 {

namespace {

// Lanes [0, n) set: the mask of maskload / maskstore for a partial vector.
MOTUS_AVX2 inline __m256i tail_mask(int n) {
  const __m256i idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), idx);
}

// 2^t, 8 lanes: vec_math.h's polynomial on the fraction, the integer part put into the
// exponent bits. t below -126 gives 2^-126 (not 0): softmax weights that small vanish in the sum.
MOTUS_AVX2 inline __m256 exp2_8(__m256 t) {
  t = _mm256_max_ps(_mm256_min_ps(t, _mm256_set1_ps(127.0f)), _mm256_set1_ps(-126.0f));
  const __m256 n = _mm256_round_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m256 f = _mm256_sub_ps(t, n);
  __m256 p = _mm256_set1_ps(1.5403530393381606e-4f);
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.3333558146428443e-3f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(9.6181291076284772e-3f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(5.5504108664821580e-2f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(2.4022650695910071e-1f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(6.9314718055994531e-1f));
  p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(1.0f));
  const __m256i e = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(p, _mm256_castsi256_ps(e));
}

MOTUS_AVX2 inline __m256 exp8(__m256 x) { return exp2_8(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f))); }

// Exact-form GELU 0.5 x (1 + erf(x / sqrt 2)), erf as vec_math.h's fast_erf.
MOTUS_AVX2 inline __m256 gelu8(__m256 x) {
  const __m256 sign_bit = _mm256_set1_ps(-0.0f);
  const __m256 z = _mm256_mul_ps(x, _mm256_set1_ps(0.70710678118654752f));
  const __m256 az = _mm256_andnot_ps(sign_bit, z);
  const __m256 t = _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_fmadd_ps(az, _mm256_set1_ps(0.3275911f), _mm256_set1_ps(1.0f)));
  __m256 y = _mm256_set1_ps(1.061405429f);
  y = _mm256_fmadd_ps(y, t, _mm256_set1_ps(-1.453152027f));
  y = _mm256_fmadd_ps(y, t, _mm256_set1_ps(1.421413741f));
  y = _mm256_fmadd_ps(y, t, _mm256_set1_ps(-0.284496736f));
  y = _mm256_fmadd_ps(y, t, _mm256_set1_ps(0.254829592f));
  const __m256 e = exp8(_mm256_sub_ps(_mm256_setzero_ps(), _mm256_mul_ps(az, az)));
  __m256 erf = _mm256_sub_ps(_mm256_set1_ps(1.0f), _mm256_mul_ps(_mm256_mul_ps(y, t), e));
  erf = _mm256_or_ps(erf, _mm256_and_ps(z, sign_bit));  // copysign(erf, z)
  return _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), x), _mm256_add_ps(_mm256_set1_ps(1.0f), erf));
}

MOTUS_AVX2 inline float hsum(__m256 v) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_movehdup_ps(s));
  return _mm_cvtss_f32(s);
}

MOTUS_AVX2 inline float hmax(__m256 v) {
  __m128 s = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_max_ps(s, _mm_movehl_ps(s, s));
  s = _mm_max_ss(s, _mm_movehdup_ps(s));
  return _mm_cvtss_f32(s);
}

// Columns [c0, c0 + 16) of the tile: bias, residual, GELU, store; n = columns of the 16 that exist.
template <int MR>
MOTUS_AVX2 inline void store_tile(__m256 (&acc)[MR][2], const Epi& e, int c0, int n) {
  const __m256i m0 = tail_mask(n), m1 = tail_mask(n - 8);
  const bool full = n >= 16;
  const __m256 b0 = _mm256_loadu_ps(e.bias + c0), b1 = _mm256_loadu_ps(e.bias + c0 + 8);  // bias is padded to 64
#pragma GCC unroll 6
  for (int r = 0; r < MR; ++r) {
    __m256 v0 = _mm256_add_ps(acc[r][0], b0), v1 = _mm256_add_ps(acc[r][1], b1);
    if (e.r) {
      const float* rr = e.r + r * e.ldr + c0;
      v0 = _mm256_add_ps(v0, full ? _mm256_loadu_ps(rr) : _mm256_maskload_ps(rr, m0));
      v1 = _mm256_add_ps(v1, full ? _mm256_loadu_ps(rr + 8) : _mm256_maskload_ps(rr + 8, m1));
    }
    if (e.gelu) {
      v0 = gelu8(v0);
      v1 = gelu8(v1);
    }
    float* yr = e.y + r * e.ldy + c0;
    if (full) {
      _mm256_storeu_ps(yr, v0);
      _mm256_storeu_ps(yr + 8, v1);
    } else {
      _mm256_maskstore_ps(yr, m0, v0);
      _mm256_maskstore_ps(yr + 8, m1, v1);
    }
  }
}

template <int MR>
MOTUS_AVX2 void tile_f32(const float* x, long ldx, const float* P, int K, const Epi& e, int c0, int n) {
  __m256 acc[MR][2];
#pragma GCC unroll 6
  for (int r = 0; r < MR; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_ps();
  const float* p = P + c0;
  for (int k = 0; k < K; ++k, p += 64) {
    const __m256 b0 = _mm256_loadu_ps(p), b1 = _mm256_loadu_ps(p + 8);
#pragma GCC unroll 6
    for (int r = 0; r < MR; ++r) {
      const __m256 a = _mm256_broadcast_ss(x + r * ldx + k);
      acc[r][0] = _mm256_fmadd_ps(a, b0, acc[r][0]);
      acc[r][1] = _mm256_fmadd_ps(a, b1, acc[r][1]);
    }
  }
  store_tile<MR>(acc, e, c0, n);
}

Epi offset_rows(const Epi& e, int m) {
  Epi o = e;
  o.y = e.y + m * e.ldy;
  if (e.r) o.r = e.r + m * e.ldr;
  return o;
}

}  // namespace

MOTUS_AVX2 void gemm_f32_rows(const float* x, long ldx, int rows, const float* panel, int K, const Epi& e) {
  note_kernel(KernelIsa::avx2);
  // Column blocks outside, rows inside: a 16-column slice of the panel (K x 64 B) stays in L1
  // while every row block of the task streams past it.
  for (int c0 = 0; c0 < e.cols; c0 += 16) {
    const int n = e.cols - c0;
    int m = 0;
    for (; m + 6 <= rows; m += 6) tile_f32<6>(x + m * ldx, ldx, panel, K, offset_rows(e, m), c0, n);
    const Epi t = offset_rows(e, m);
    const float* xm = x + m * ldx;
    switch (rows - m) {
      case 5: tile_f32<5>(xm, ldx, panel, K, t, c0, n); break;
      case 4: tile_f32<4>(xm, ldx, panel, K, t, c0, n); break;
      case 3: tile_f32<3>(xm, ldx, panel, K, t, c0, n); break;
      case 2: tile_f32<2>(xm, ldx, panel, K, t, c0, n); break;
      case 1: tile_f32<1>(xm, ldx, panel, K, t, c0, n); break;
      default: break;
    }
  }
}

long attention_head_scratch_floats(int Lk, int dh) {
  const long Lp = (Lk + 15) / 16 * 16;
  return Lp * (dh + 6) + 16;
}

namespace {

// Scores of 6 query rows against all keys: s[r][j] = scale * q_r . k_j over the transposed K.
MOTUS_AVX2 void scores6(const float* const* qr, const float* kt, int Lp, int dh, float scale, float* s) {
  const __m256 sc = _mm256_set1_ps(scale);
  for (int jb = 0; jb < Lp; jb += 16) {
    __m256 acc[6][2];
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_ps();
    for (int d = 0; d < dh; ++d) {
      const float* p = kt + static_cast<long>(d) * Lp + jb;
      const __m256 b0 = _mm256_load_ps(p), b1 = _mm256_load_ps(p + 8);
#pragma GCC unroll 6
      for (int r = 0; r < 6; ++r) {
        const __m256 a = _mm256_broadcast_ss(qr[r] + d);
        acc[r][0] = _mm256_fmadd_ps(a, b0, acc[r][0]);
        acc[r][1] = _mm256_fmadd_ps(a, b1, acc[r][1]);
      }
    }
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) {
      _mm256_store_ps(s + static_cast<long>(r) * Lp + jb, _mm256_mul_ps(acc[r][0], sc));
      _mm256_store_ps(s + static_cast<long>(r) * Lp + jb + 8, _mm256_mul_ps(acc[r][1], sc));
    }
  }
}

// In place over [0, Lk), s holding scores times log2(e): s = 2^(s - max), zero past Lk up to the
// next multiple of 8; returns 1 / sum.
MOTUS_AVX2 float softmax_row(float* s, int Lk) {
  const int full = Lk & ~7;
  const int tail = Lk - full;
  const __m256 ninf = _mm256_set1_ps(-INFINITY);
  const __m256 tm = _mm256_castsi256_ps(tail_mask(tail));
  __m256 m = ninf;
  for (int j = 0; j < full; j += 8) m = _mm256_max_ps(m, _mm256_load_ps(s + j));
  if (tail) m = _mm256_max_ps(m, _mm256_blendv_ps(ninf, _mm256_load_ps(s + full), tm));
  const __m256 mx = _mm256_set1_ps(hmax(m));
  __m256 sum = _mm256_setzero_ps();
  for (int j = 0; j < full; j += 8) {
    const __m256 e = exp2_8(_mm256_sub_ps(_mm256_load_ps(s + j), mx));
    _mm256_store_ps(s + j, e);
    sum = _mm256_add_ps(sum, e);
  }
  if (tail) {
    const __m256 e = _mm256_and_ps(tm, exp2_8(_mm256_sub_ps(_mm256_load_ps(s + full), mx)));
    _mm256_store_ps(s + full, e);
    sum = _mm256_add_ps(sum, e);
  }
  return 1.0f / hsum(sum);
}

// Loads and stores of 8 columns: plain when the tile is full width, masked at a head's tail.
template <bool Full>
MOTUS_AVX2 inline __m256 load8(const float* p, __m256i m) {
  if constexpr (Full) return _mm256_loadu_ps(p);
  else return _mm256_maskload_ps(p, m);
}
template <bool Full>
MOTUS_AVX2 inline void store8(float* p, __m256i m, __m256 v) {
  if constexpr (Full) _mm256_storeu_ps(p, v);
  else _mm256_maskstore_ps(p, m, v);
}

// out[r][c0, c0+16) = (P row r . V[:, c0, c0+16)) * inv[r] for 6 score rows (stride Lp); n =
// head columns left from c0; rows >= `rows` are computed on valid scratch but not stored.
// `Full` (n >= 16, every head width the models use) is its own instantiation: with the tail
// masks live in the loop, the 12 accumulators no longer fit the 16 ymm registers and the
// compiler spilled them to the stack on every key (measured: the hottest lines of attention).
template <bool Full>
MOTUS_AVX2 void pv_tile(const float* s, long Lp, const float* v, long ldv, int Lk, int c0, int n, const float* inv,
                        float* out, long ldo, int rows) {
  __m256 acc[6][2];
#pragma GCC unroll 6
  for (int r = 0; r < 6; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_ps();
  const __m256i m0 = tail_mask(std::min(n, 8)), m1 = tail_mask(std::clamp(n - 8, 0, 8));
  const float* vc = v + c0;
  for (int k = 0; k < Lk; ++k, vc += ldv) {
    const __m256 b0 = load8<Full>(vc, m0), b1 = load8<Full>(vc + 8, m1);
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r) {
      const __m256 a = _mm256_broadcast_ss(s + r * Lp + k);
      acc[r][0] = _mm256_fmadd_ps(a, b0, acc[r][0]);
      acc[r][1] = _mm256_fmadd_ps(a, b1, acc[r][1]);
    }
  }
  // Unrolled with constant indices: a loop to `rows` would index acc at run time and keep the
  // whole array in memory (stored back on every key).
#pragma GCC unroll 6
  for (int r = 0; r < 6; ++r) {
    if (r >= rows) break;
    const __m256 sc = _mm256_set1_ps(inv[r]);
    float* o = out + r * ldo + c0;
    store8<Full>(o, m0, _mm256_mul_ps(acc[r][0], sc));
    store8<Full>(o + 8, m1, _mm256_mul_ps(acc[r][1], sc));
  }
}

}  // namespace

MOTUS_AVX2 void attention_head(const float* q, long ldq, int Lq, const float* k, long ldk, const float* v, long ldv,
                               int Lk, int dh, float scale, float* out, long ldo, float* scratch) {
  note_kernel(KernelIsa::avx2);
  const int Lp = (Lk + 15) / 16 * 16;
  const float scale2 = scale * 1.44269504088896341f;  // softmax in base 2: e^x = 2^(x log2 e)
  float* kt = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(scratch) + 31) & ~uintptr_t(31));
  float* s = kt + static_cast<long>(dh) * Lp;
  for (int j = 0; j < Lk; ++j)
    for (int d = 0; d < dh; ++d) kt[static_cast<long>(d) * Lp + j] = k[j * ldk + d];
  for (int d = 0; d < dh; ++d)
    for (int j = Lk; j < Lp; ++j) kt[static_cast<long>(d) * Lp + j] = 0.0f;
  for (int i0 = 0; i0 < Lq; i0 += 6) {
    const int rows = std::min(6, Lq - i0);
    const float* qr[6];
    float inv[6];
    for (int r = 0; r < 6; ++r) qr[r] = q + (i0 + std::min(r, rows - 1)) * ldq;  // tail rows repeat the last
    scores6(qr, kt, Lp, dh, scale2, s);
    for (int r = 0; r < 6; ++r) inv[r] = softmax_row(s + static_cast<long>(r) * Lp, Lk);
    for (int c0 = 0; c0 < dh; c0 += 16)
      (dh - c0 >= 16 ? pv_tile<true> : pv_tile<false>)(s, Lp, v, ldv, Lk, c0, dh - c0, inv, out + i0 * ldo, ldo, rows);
  }
}

MOTUS_AVX2 void layer_norm_rows(const float* x, int rows, int C, const float* g, const float* b, float eps, float* y) {
  note_kernel(KernelIsa::avx2);
  const int full = C & ~7;
  const __m256i tm = tail_mask(C - full);
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + static_cast<long>(r) * C;
    float* yr = y + static_cast<long>(r) * C;
    __m256 s = _mm256_setzero_ps();
    for (int c = 0; c < full; c += 8) s = _mm256_add_ps(s, _mm256_loadu_ps(xr + c));
    if (full < C) s = _mm256_add_ps(s, _mm256_maskload_ps(xr + full, tm));
    const float mean = hsum(s) / C;
    const __m256 mv = _mm256_set1_ps(mean);
    __m256 var = _mm256_setzero_ps();
    for (int c = 0; c < full; c += 8) {
      const __m256 d = _mm256_sub_ps(_mm256_loadu_ps(xr + c), mv);
      var = _mm256_fmadd_ps(d, d, var);
    }
    if (full < C) {
      const __m256 d = _mm256_and_ps(_mm256_castsi256_ps(tm), _mm256_sub_ps(_mm256_maskload_ps(xr + full, tm), mv));
      var = _mm256_fmadd_ps(d, d, var);
    }
    const __m256 rs = _mm256_set1_ps(1.0f / std::sqrt(hsum(var) / C + eps));
    for (int c = 0; c < full; c += 8) {
      const __m256 d = _mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(xr + c), mv), rs);
      _mm256_storeu_ps(yr + c, _mm256_fmadd_ps(d, _mm256_loadu_ps(g + c), _mm256_loadu_ps(b + c)));
    }
    if (full < C) {
      const __m256 d = _mm256_mul_ps(_mm256_sub_ps(_mm256_maskload_ps(xr + full, tm), mv), rs);
      _mm256_maskstore_ps(yr + full, tm,
                          _mm256_fmadd_ps(d, _mm256_maskload_ps(g + full, tm), _mm256_maskload_ps(b + full, tm)));
    }
  }
}

}  // namespace motus::ops::avx2
