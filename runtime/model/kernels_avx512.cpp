// AVX-512 micro-kernels. GEMM: 6 rows x 64 columns of accumulators (24 zmm) per tile, the
// panel streamed k by k, input elements broadcast; every output element is one fixed chain of
// FMAs over k, whatever the tiling, so results do not depend on how work is split.
// Attention: one head per call, K transposed once, scores of 12 query rows at a time kept in
// scratch (L1-sized), softmax normalisation folded into the output scaling.
#include "runtime/model/kernels_avx512.h"

#include "runtime/model/cpu_features.h"
#include "runtime/model/kernel_table.h"

#include <immintrin.h>

#ifndef _WIN32
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <cpuid.h>

#define MOTUS_AVX512 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,fma")))
#define MOTUS_AVX512_BF16 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,fma,avx512bf16")))
#define MOTUS_AMX __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,fma,avx512bf16,amx-tile,amx-bf16")))

namespace motus::ops::avx512 {

namespace {

// 2^t, 16 lanes: the polynomial of vec_math.h's fast_exp on the fraction, scalef for the integer
// part (scalef takes very negative exponents to 0, so t needs no lower clamp).
MOTUS_AVX512 inline __m512 exp2_16(__m512 t) {
  const __m512 n = _mm512_roundscale_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m512 f = _mm512_sub_ps(t, n);
  __m512 p = _mm512_set1_ps(1.5403530393381606e-4f);
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.3333558146428443e-3f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(9.6181291076284772e-3f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(5.5504108664821580e-2f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(2.4022650695910071e-1f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(6.9314718055994531e-1f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.0f));
  return _mm512_scalef_ps(p, n);
}

// e^x, 16 lanes.
MOTUS_AVX512 inline __m512 exp16(__m512 x) {
  x = _mm512_max_ps(_mm512_min_ps(x, _mm512_set1_ps(88.7f)), _mm512_set1_ps(-87.3f));
  return exp2_16(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)));
}

// Exact-form GELU 0.5 x (1 + erf(x / sqrt 2)), erf as vec_math.h's fast_erf.
MOTUS_AVX512 inline __m512 gelu16(__m512 x) {
  const __m512 z = _mm512_mul_ps(x, _mm512_set1_ps(0.70710678118654752f));
  const __m512 az = _mm512_abs_ps(z);
  const __m512 t = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_fmadd_ps(az, _mm512_set1_ps(0.3275911f), _mm512_set1_ps(1.0f)));
  __m512 y = _mm512_set1_ps(1.061405429f);
  y = _mm512_fmadd_ps(y, t, _mm512_set1_ps(-1.453152027f));
  y = _mm512_fmadd_ps(y, t, _mm512_set1_ps(1.421413741f));
  y = _mm512_fmadd_ps(y, t, _mm512_set1_ps(-0.284496736f));
  y = _mm512_fmadd_ps(y, t, _mm512_set1_ps(0.254829592f));
  const __m512 e = exp16(_mm512_sub_ps(_mm512_setzero_ps(), _mm512_mul_ps(az, az)));
  __m512 erf = _mm512_sub_ps(_mm512_set1_ps(1.0f), _mm512_mul_ps(_mm512_mul_ps(y, t), e));
  // copysign(erf, z)
  const __m512i sign = _mm512_and_si512(_mm512_castps_si512(z), _mm512_set1_epi32(static_cast<int>(0x80000000u)));
  erf = _mm512_castsi512_ps(_mm512_or_si512(_mm512_castps_si512(erf), sign));
  return _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(0.5f), x), _mm512_add_ps(_mm512_set1_ps(1.0f), erf));
}

MOTUS_AVX512 inline __mmask16 tail_mask(int n) {
  return n >= 16 ? static_cast<__mmask16>(0xFFFF) : (n <= 0 ? 0 : static_cast<__mmask16>((1u << n) - 1));
}

template <int MR>
MOTUS_AVX512 inline void store_tile(__m512 (&acc)[MR][4], const Epi& e) {
  __mmask16 m[4];
  for (int j = 0; j < 4; ++j) m[j] = tail_mask(e.cols - 16 * j);
#pragma GCC unroll 6
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) {
      if (!m[j]) continue;
      __m512 v = _mm512_add_ps(acc[r][j], _mm512_loadu_ps(e.bias + 16 * j));
      if (e.r) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(m[j], e.r + r * e.ldr + 16 * j));
      if (e.gelu) v = gelu16(v);
      _mm512_mask_storeu_ps(e.y + r * e.ldy + 16 * j, m[j], v);
    }
  }
}

template <int MR>
MOTUS_AVX512 void tile_f32(const float* x, long ldx, const float* P, int K, const Epi& e) {
  __m512 acc[MR][4];
#pragma GCC unroll 6
  for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) acc[r][j] = _mm512_setzero_ps();
  for (int k = 0; k < K; ++k) {
    const float* p = P + static_cast<long>(k) * 64;
    const __m512 b0 = _mm512_loadu_ps(p), b1 = _mm512_loadu_ps(p + 16), b2 = _mm512_loadu_ps(p + 32),
                 b3 = _mm512_loadu_ps(p + 48);
#pragma GCC unroll 6
    for (int r = 0; r < MR; ++r) {
      const __m512 a = _mm512_set1_ps(x[r * ldx + k]);
      acc[r][0] = _mm512_fmadd_ps(a, b0, acc[r][0]);
      acc[r][1] = _mm512_fmadd_ps(a, b1, acc[r][1]);
      acc[r][2] = _mm512_fmadd_ps(a, b2, acc[r][2]);
      acc[r][3] = _mm512_fmadd_ps(a, b3, acc[r][3]);
    }
  }
  store_tile<MR>(acc, e);
}

template <int MR>
MOTUS_AVX512_BF16 void tile_bf16(const uint32_t* a, long lda, const uint16_t* P, int K2, const Epi& e) {
  __m512 acc[MR][4];
#pragma GCC unroll 6
  for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < 4; ++j) acc[r][j] = _mm512_setzero_ps();
  for (int kk = 0; kk < K2; ++kk) {
    const uint16_t* p = P + static_cast<long>(kk) * 128;
    const __m512bh b0 = (__m512bh)_mm512_loadu_si512(p), b1 = (__m512bh)_mm512_loadu_si512(p + 32),
                   b2 = (__m512bh)_mm512_loadu_si512(p + 64), b3 = (__m512bh)_mm512_loadu_si512(p + 96);
#pragma GCC unroll 6
    for (int r = 0; r < MR; ++r) {
      const __m512bh av = (__m512bh)_mm512_set1_epi32(static_cast<int>(a[r * lda + kk]));
      acc[r][0] = _mm512_dpbf16_ps(acc[r][0], av, b0);
      acc[r][1] = _mm512_dpbf16_ps(acc[r][1], av, b1);
      acc[r][2] = _mm512_dpbf16_ps(acc[r][2], av, b2);
      acc[r][3] = _mm512_dpbf16_ps(acc[r][3], av, b3);
    }
  }
  store_tile<MR>(acc, e);
}

Epi offset_rows(const Epi& e, int m) {
  Epi o = e;
  o.y = e.y + m * e.ldy;
  if (e.r) o.r = e.r + m * e.ldr;
  return o;
}

}  // namespace

MOTUS_AVX512 void gemm_f32_rows(const float* x, long ldx, int rows, const float* panel, int K, const Epi& e) {
  note_kernel(KernelIsa::avx512);
  int m = 0;
  for (; m + 6 <= rows; m += 6) tile_f32<6>(x + m * ldx, ldx, panel, K, offset_rows(e, m));
  const Epi t = offset_rows(e, m);
  switch (rows - m) {
    case 5: tile_f32<5>(x + m * ldx, ldx, panel, K, t); break;
    case 4: tile_f32<4>(x + m * ldx, ldx, panel, K, t); break;
    case 3: tile_f32<3>(x + m * ldx, ldx, panel, K, t); break;
    case 2: tile_f32<2>(x + m * ldx, ldx, panel, K, t); break;
    case 1: tile_f32<1>(x + m * ldx, ldx, panel, K, t); break;
    default: break;
  }
}

MOTUS_AVX512_BF16 void gemm_bf16_rows(const uint32_t* a, long lda, int rows, const uint16_t* panel, int K2,
                                      const Epi& e) {
  note_kernel(KernelIsa::avx512);
  int m = 0;
  for (; m + 6 <= rows; m += 6) tile_bf16<6>(a + m * lda, lda, panel, K2, offset_rows(e, m));
  const Epi t = offset_rows(e, m);
  switch (rows - m) {
    case 5: tile_bf16<5>(a + m * lda, lda, panel, K2, t); break;
    case 4: tile_bf16<4>(a + m * lda, lda, panel, K2, t); break;
    case 3: tile_bf16<3>(a + m * lda, lda, panel, K2, t); break;
    case 2: tile_bf16<2>(a + m * lda, lda, panel, K2, t); break;
    case 1: tile_bf16<1>(a + m * lda, lda, panel, K2, t); break;
    default: break;
  }
}

MOTUS_AVX512_BF16 void to_bf16_pairs(const float* x, long ldx, int rows, int K, uint32_t* a, long lda, int K2,
                                     int pad_rows) {
  note_kernel(KernelIsa::avx512);
  const int used = (K + 1) / 2;
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + r * ldx;
    uint32_t* aw = a + r * lda;
    uint16_t* ar = reinterpret_cast<uint16_t*>(aw);
    int k = 0;
    for (; k + 32 <= K; k += 32) {
      const __m512bh v = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(xr + k + 16), _mm512_loadu_ps(xr + k));
      _mm512_storeu_si512(ar + k, (__m512i)v);
    }
    if (k < K) {
      const int n = K - k;
      const __m512 lo = _mm512_maskz_loadu_ps(tail_mask(n), xr + k);
      const __m512 hi = _mm512_maskz_loadu_ps(tail_mask(n - 16), xr + k + 16);
      const __m512bh v = _mm512_cvtne2ps_pbh(hi, lo);
      // Whole pairs (the odd tail's partner is the zero from the masked load).
      _mm512_mask_storeu_epi32(ar + k, tail_mask(used - k / 2), (__m512i)v);
    }
    for (int w = used; w < K2; ++w) aw[w] = 0;
  }
  for (int r = rows; r < pad_rows; ++r)
    for (int w = 0; w < K2; ++w) a[r * lda + w] = 0;
}

MOTUS_AVX512_BF16 void to_bf16_split(const float* x, long ldx, int rows, int K, uint32_t* a, long lda, int K2,
                                     int pad_rows) {
  note_kernel(KernelIsa::avx512);
  const int used = (K + 1) / 2;
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + r * ldx;
    uint16_t* hi = reinterpret_cast<uint16_t*>(a + r * lda);
    uint16_t* lo = reinterpret_cast<uint16_t*>(a + r * lda + K2);
    for (int k = 0; k < K; k += 32) {
      const __m512 x0 = _mm512_maskz_loadu_ps(tail_mask(K - k), xr + k);
      const __m512 x1 = _mm512_maskz_loadu_ps(tail_mask(K - k - 16), xr + k + 16);
      const __m512bh h = _mm512_cvtne2ps_pbh(x1, x0);
      // bf16 -> fp32 is a shift into the high half; the remainder rounds to the low term.
      const __m512i hw = (__m512i)h;
      const __m512 h0 = _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm512_castsi512_si256(hw)), 16));
      const __m512 h1 =
          _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm512_extracti64x4_epi64(hw, 1)), 16));
      const __m512bh l = _mm512_cvtne2ps_pbh(_mm512_sub_ps(x1, h1), _mm512_sub_ps(x0, h0));
      const __mmask16 m = tail_mask(used - k / 2);
      _mm512_mask_storeu_epi32(hi + k, m, hw);
      _mm512_mask_storeu_epi32(lo + k, m, (__m512i)l);
    }
    for (int w = used; w < K2; ++w) a[r * lda + w] = a[r * lda + K2 + w] = 0;
  }
  for (int r = rows; r < pad_rows; ++r)
    for (int w = 0; w < 2 * K2; ++w) a[r * lda + w] = 0;
}

bool amx_enable() {
  static const bool ok = [] {
    if (!cpu_has_avx512_bf16() || !amx_allowed()) return false;
    unsigned eax, ebx, ecx, edx;
    if (!__get_cpuid_count(7, 0, &eax, &ebx, &ecx, &edx)) return false;
    const bool tile = edx & (1u << 24), bf16 = edx & (1u << 22);
    if (!tile || !bf16) return false;
#ifdef _WIN32
    return false;  // Windows grants AMX state through XSAVE feature opt-in; not asked for here
#else
    constexpr long kReqXcompPerm = 0x1023, kXtiledata = 18;  // Linux arch_prctl
    return syscall(SYS_arch_prctl, kReqXcompPerm, kXtiledata) == 0;
#endif
  }();
  return ok;
}

namespace {
struct alignas(64) TileConfig {
  uint8_t palette = 1, start_row = 0;
  uint8_t reserved[14] = {};
  uint16_t colsb[16] = {};
  uint8_t rows[16] = {};
};
}  // namespace

MOTUS_AMX void gemm_amx_block(const uint32_t* a, long lda, int rows, const uint16_t* panel, int K2, float* c,
                              const Epi& e) {
  note_kernel(KernelIsa::avx512);
#ifdef _WIN32
  // Never reached: amx_enable() is false on Windows, and GCC 12's tile load/store intrinsics take
  // the stride as a `long`, which is 32 bits there and not a valid address index.
  std::abort();
#else
  // Per 16-row group: tmm0-3 C (16 x 64 fp32), tmm4 A high part, tmm5 A low part, tmm6 B.
  TileConfig cfg;
  for (int t = 0; t < 8; ++t) {
    cfg.rows[t] = 16;
    cfg.colsb[t] = 64;
  }
  _tile_loadconfig(&cfg);
  const long sa = lda * 4;
  for (int g = 0; g < (rows > 16 ? 2 : 1); ++g) {
    const uint32_t* ag = a + g * 16 * lda;
    _tile_zero(0);
    _tile_zero(1);
    _tile_zero(2);
    _tile_zero(3);
    for (int kk = 0; kk < K2; kk += 16) {
      const uint16_t* b = panel + static_cast<long>(kk) * 128;
      _tile_loadd(4, ag + kk, sa);
      _tile_loadd(5, ag + K2 + kk, sa);
#define MOTUS_AMX_COL(cb)                \
  _tile_loadd(6, b + (cb) * 32, 256);    \
  _tile_dpbf16ps(cb, 4, 6);              \
  _tile_dpbf16ps(cb, 5, 6);
      MOTUS_AMX_COL(0)
      MOTUS_AMX_COL(1)
      MOTUS_AMX_COL(2)
      MOTUS_AMX_COL(3)
#undef MOTUS_AMX_COL
    }
    float* cg = c + g * 16 * 64;
    _tile_stored(0, cg, 256);
    _tile_stored(1, cg + 16, 256);
    _tile_stored(2, cg + 32, 256);
    _tile_stored(3, cg + 48, 256);
  }
  _tile_release();
  __mmask16 m[4];
  for (int j = 0; j < 4; ++j) m[j] = tail_mask(e.cols - 16 * j);
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < 4; ++j) {
      if (!m[j]) continue;
      __m512 v = _mm512_add_ps(_mm512_loadu_ps(c + r * 64 + 16 * j), _mm512_loadu_ps(e.bias + 16 * j));
      if (e.r) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(m[j], e.r + r * e.ldr + 16 * j));
      if (e.gelu) v = gelu16(v);
      _mm512_mask_storeu_ps(e.y + r * e.ldy + 16 * j, m[j], v);
    }
#endif
}

long attention_head_scratch_floats(int Lk, int dh) {
  const long Lp = (Lk + 63) / 64 * 64;
  return Lp * (dh + 12) + 64;
}

namespace {

// Scores of 6 query rows against all keys: s[r][j] = scale * q_r . k_j over the transposed K.
MOTUS_AVX512 void scores6(const float* const* qr, const float* kt, int Lp, int dh, float scale, float* s) {
  const __m512 sc = _mm512_set1_ps(scale);
  for (int jb = 0; jb < Lp; jb += 64) {
    __m512 acc[6][4];
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r)
#pragma GCC unroll 4
      for (int j = 0; j < 4; ++j) acc[r][j] = _mm512_setzero_ps();
    for (int d = 0; d < dh; ++d) {
      const float* p = kt + static_cast<long>(d) * Lp + jb;
      const __m512 b0 = _mm512_loadu_ps(p), b1 = _mm512_loadu_ps(p + 16), b2 = _mm512_loadu_ps(p + 32),
                   b3 = _mm512_load_ps(p + 48);
#pragma GCC unroll 6
      for (int r = 0; r < 6; ++r) {
        const __m512 a = _mm512_set1_ps(qr[r][d]);
        acc[r][0] = _mm512_fmadd_ps(a, b0, acc[r][0]);
        acc[r][1] = _mm512_fmadd_ps(a, b1, acc[r][1]);
        acc[r][2] = _mm512_fmadd_ps(a, b2, acc[r][2]);
        acc[r][3] = _mm512_fmadd_ps(a, b3, acc[r][3]);
      }
    }
#pragma GCC unroll 6
    for (int r = 0; r < 6; ++r)
#pragma GCC unroll 4
      for (int j = 0; j < 4; ++j) _mm512_store_ps(s + static_cast<long>(r) * Lp + jb + 16 * j, _mm512_mul_ps(acc[r][j], sc));
  }
}

// In place over [0, Lk) (the padding is never read): s = 2^(s - max), s holding scores times
// log2(e); returns 1 / sum.
MOTUS_AVX512 float softmax_row(float* s, int Lk) {
  const int full = Lk & ~15;
  __m512 m = _mm512_set1_ps(-INFINITY);
  for (int j = 0; j < full; j += 16) m = _mm512_max_ps(m, _mm512_load_ps(s + j));
  const __mmask16 tm = tail_mask(Lk - full);
  if (tm) m = _mm512_mask_max_ps(m, tm, m, _mm512_load_ps(s + full));
  const __m512 mx = _mm512_set1_ps(_mm512_reduce_max_ps(m));
  __m512 sum = _mm512_setzero_ps();
  for (int j = 0; j < full; j += 16) {
    const __m512 e = exp2_16(_mm512_sub_ps(_mm512_load_ps(s + j), mx));
    _mm512_store_ps(s + j, e);
    sum = _mm512_add_ps(sum, e);
  }
  if (tm) {
    const __m512 e = _mm512_maskz_mov_ps(tm, exp2_16(_mm512_sub_ps(_mm512_load_ps(s + full), mx)));
    _mm512_store_ps(s + full, e);
    sum = _mm512_add_ps(sum, e);
  }
  return 1.0f / _mm512_reduce_add_ps(sum);
}

// out rows = (P rows . V) * inv for MR consecutive score rows (stride Lp), NV zmm of the head
// width; rows >= `rows` are computed (valid scratch) but not stored. Indices are compile-time
// so the accumulators stay in registers.
template <int MR, int NV>
MOTUS_AVX512 void pv_tile(const float* s, long Lp, const float* v, long ldv, int Lk, int dh, const float* inv,
                          float* out, long ldo, int rows) {
  __m512 acc[MR][NV];
  const float* p[MR];
#pragma GCC unroll 12
  for (int r = 0; r < MR; ++r) {
    p[r] = s + r * Lp;
#pragma GCC unroll 4
    for (int j = 0; j < NV; ++j) acc[r][j] = _mm512_setzero_ps();
  }
  __mmask16 m[NV];
#pragma GCC unroll 4
  for (int j = 0; j < NV; ++j) m[j] = tail_mask(dh - 16 * j);
  for (int k = 0; k < Lk; ++k) {
    const float* vr = v + k * ldv;
    __m512 b[NV];
#pragma GCC unroll 4
    for (int j = 0; j < NV; ++j) b[j] = _mm512_maskz_loadu_ps(m[j], vr + 16 * j);
#pragma GCC unroll 12
    for (int r = 0; r < MR; ++r) {
      const __m512 a = _mm512_set1_ps(p[r][k]);
#pragma GCC unroll 4
      for (int j = 0; j < NV; ++j) acc[r][j] = _mm512_fmadd_ps(a, b[j], acc[r][j]);
    }
  }
#pragma GCC unroll 12
  for (int r = 0; r < MR; ++r) {
    if (r >= rows) break;
#pragma GCC unroll 4
    for (int j = 0; j < NV; ++j)
      _mm512_mask_storeu_ps(out + r * ldo + 16 * j, m[j], _mm512_mul_ps(acc[r][j], _mm512_set1_ps(inv[r])));
  }
}

}  // namespace

MOTUS_AVX512 void attention_head(const float* q, long ldq, int Lq, const float* k, long ldk, const float* v, long ldv,
                                 int Lk, int dh, float scale, float* out, long ldo, float* scratch) {
  note_kernel(KernelIsa::avx512);
  const int Lp = (Lk + 63) / 64 * 64;
  const float scale2 = scale * 1.44269504088896341f;  // softmax in base 2: e^x = 2^(x log2 e)
  float* kt = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(scratch) + 63) & ~uintptr_t(63));
  float* s = kt + static_cast<long>(dh) * Lp;
  // Row by row (contiguous reads), scattered over dh rows of the transpose.
  for (int j = 0; j < Lk; ++j)
    for (int d = 0; d < dh; ++d) kt[static_cast<long>(d) * Lp + j] = k[j * ldk + d];
  for (int d = 0; d < dh; ++d)
    for (int j = Lk; j < Lp; ++j) kt[static_cast<long>(d) * Lp + j] = 0.0f;
  for (int i0 = 0; i0 < Lq; i0 += 12) {
    const int rows = std::min(12, Lq - i0);
    const float* qr[12];
    float inv[12];
    for (int r = 0; r < 12; ++r) qr[r] = q + (i0 + std::min(r, rows - 1)) * ldq;  // tail rows repeat the last
    scores6(qr, kt, Lp, dh, scale2, s);
    if (rows > 6) scores6(qr + 6, kt, Lp, dh, scale2, s + 6L * Lp);
    const int live = rows > 6 ? 12 : 6;  // score rows written (all valid scratch)
    for (int r = 0; r < live; ++r) inv[r] = softmax_row(s + static_cast<long>(r) * Lp, Lk);
    float* o = out + i0 * ldo;
    if (dh <= 16) {
      if (rows > 6) pv_tile<12, 1>(s, Lp, v, ldv, Lk, dh, inv, o, ldo, rows);
      else pv_tile<6, 1>(s, Lp, v, ldv, Lk, dh, inv, o, ldo, rows);
    } else if (dh <= 32) {
      if (rows > 6) pv_tile<12, 2>(s, Lp, v, ldv, Lk, dh, inv, o, ldo, rows);
      else pv_tile<6, 2>(s, Lp, v, ldv, Lk, dh, inv, o, ldo, rows);
    } else if (dh <= 48) {
      pv_tile<6, 3>(s, Lp, v, ldv, Lk, dh, inv, o, ldo, std::min(rows, 6));
      if (rows > 6) pv_tile<6, 3>(s + 6 * Lp, Lp, v, ldv, Lk, dh, inv + 6, o + 6 * ldo, ldo, rows - 6);
    } else {
      pv_tile<6, 4>(s, Lp, v, ldv, Lk, dh, inv, o, ldo, std::min(rows, 6));
      if (rows > 6) pv_tile<6, 4>(s + 6 * Lp, Lp, v, ldv, Lk, dh, inv + 6, o + 6 * ldo, ldo, rows - 6);
    }
  }
}

MOTUS_AVX512 void layer_norm_rows(const float* x, int rows, int C, const float* g, const float* b, float eps, float* y) {
  note_kernel(KernelIsa::avx512);
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + static_cast<long>(r) * C;
    float* yr = y + static_cast<long>(r) * C;
    __m512 s = _mm512_setzero_ps();
    for (int c = 0; c < C; c += 16) s = _mm512_add_ps(s, _mm512_maskz_loadu_ps(tail_mask(C - c), xr + c));
    const float mean = _mm512_reduce_add_ps(s) / C;
    const __m512 mv = _mm512_set1_ps(mean);
    __m512 v = _mm512_setzero_ps();
    for (int c = 0; c < C; c += 16) {
      const __mmask16 m = tail_mask(C - c);
      const __m512 d = _mm512_maskz_sub_ps(m, _mm512_maskz_loadu_ps(m, xr + c), mv);
      v = _mm512_fmadd_ps(d, d, v);
    }
    const __m512 rs = _mm512_set1_ps(1.0f / std::sqrt(_mm512_reduce_add_ps(v) / C + eps));
    for (int c = 0; c < C; c += 16) {
      const __mmask16 m = tail_mask(C - c);
      const __m512 d = _mm512_mul_ps(_mm512_sub_ps(_mm512_maskz_loadu_ps(m, xr + c), mv), rs);
      _mm512_mask_storeu_ps(yr + c, m, _mm512_fmadd_ps(d, _mm512_maskz_loadu_ps(m, g + c), _mm512_maskz_loadu_ps(m, b + c)));
    }
  }
}

}  // namespace motus::ops::avx512
