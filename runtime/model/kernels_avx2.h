// The engine's AVX2 + FMA kernels (kernels_avx2.cpp, compiled with target attributes and called
// only after cpu_features.h says the CPU has the instructions): what most desktop CPUs run
// (Intel before AVX-512 returned, AMD Zen 1-3). Same contracts and packed-weight layout as the
// AVX-512 kernels (kernels_avx512.h), so packed_linear.cpp and the ops pick either at run time.
#pragma once
#include "runtime/model/kernels_avx512.h"

namespace motus::ops::avx2 {

using Epi = avx512::Epi;

// Rows [0, rows) of x (stride ldx) times one fp32 panel (K x 64), epilogue e.
void gemm_f32_rows(const float* x, long ldx, int rows, const float* panel, int K, const Epi& e);

// softmax(q k^T * scale) v for one head (dh <= 64); scratch: attention_head_scratch_floats.
void attention_head(const float* q, long ldq, int Lq, const float* k, long ldk, const float* v, long ldv, int Lk,
                    int dh, float scale, float* out, long ldo, float* scratch);
long attention_head_scratch_floats(int Lk, int dh);

// Row-wise LayerNorm (x and y may alias), the portable kernel's two-pass arithmetic.
void layer_norm_rows(const float* x, int rows, int C, const float* g, const float* b, float eps, float* y);

}  // namespace motus::ops::avx2
