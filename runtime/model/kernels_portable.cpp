#include "runtime/model/kernels_portable.h"

#include <cmath>

#include "runtime/model/kernel_table.h"
#include "runtime/model/vec_math.h"

// One body, three named copies, each compiled for its target. Named copies rather than GCC's
// target_clones: an ifunc resolver picks from cpuid alone and would ignore MOTUS_ISA, and
// PE/COFF (the Windows build) has no ifunc at all.
#define MOTUS_PORTABLE_COPIES(ret, name, params, args)                                                             \
  static inline __attribute__((always_inline)) ret name##_body params;                                            \
  __attribute__((target("avx512f"))) static ret name##_avx512 params {                                            \
    note_kernel(KernelIsa::avx512);                                                                               \
    return name##_body args;                                                                                      \
  }                                                                                                               \
  __attribute__((target("avx2"))) static ret name##_avx2 params {                                                 \
    note_kernel(KernelIsa::avx2);                                                                                 \
    return name##_body args;                                                                                      \
  }                                                                                                               \
  static ret name##_generic params {                                                                              \
    note_kernel(KernelIsa::generic);                                                                              \
    return name##_body args;                                                                                      \
  }                                                                                                               \
  static inline __attribute__((always_inline)) ret name##_body params

namespace motus::ops::portable {

namespace {

MOTUS_PORTABLE_COPIES(void, softmax_rows, (float* s, int rows, int cols), (s, rows, cols)) {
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

MOTUS_PORTABLE_COPIES(void, layer_norm_rows,
                      (const float* x, int rows, int C, const float* g, const float* b, float eps, float* y),
                      (x, rows, C, g, b, eps, y)) {
  for (int r = 0; r < rows; ++r) {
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

MOTUS_PORTABLE_COPIES(void, gelu_erf, (float* x, long n), (x, n)) {
  for (long i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + fast_erf(x[i] * 0.70710678118654752f));
}

MOTUS_PORTABLE_COPIES(void, gelu_tanh, (float* x, long n), (x, n)) {
  for (long i = 0; i < n; ++i) {
    const float u = 0.7978845608028654f * (x[i] + 0.044715f * x[i] * x[i] * x[i]);
    const float th = 1.0f - 2.0f / (1.0f + fast_exp(2.0f * u));
    x[i] = 0.5f * x[i] * (1.0f + th);
  }
}

}  // namespace

const Kernels& kernels_for(KernelIsa isa) {
  static const Kernels generic{softmax_rows_generic, layer_norm_rows_generic, gelu_erf_generic, gelu_tanh_generic};
  static const Kernels avx2{softmax_rows_avx2, layer_norm_rows_avx2, gelu_erf_avx2, gelu_tanh_avx2};
  static const Kernels avx512{softmax_rows_avx512, layer_norm_rows_avx512, gelu_erf_avx512, gelu_tanh_avx512};
  switch (isa) {
    case KernelIsa::avx512: return avx512;
    case KernelIsa::avx2: return avx2;
    default: return generic;
  }
}

}  // namespace motus::ops::portable
