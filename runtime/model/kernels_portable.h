// The portable loops of the OpenBLAS path: plain C++ that the compiler vectorises, compiled once
// per ISA (baseline x86-64, AVX2, AVX-512F) so the kernel table (kernel_table.h) can take the
// copy that MOTUS_ISA allows. Same contracts whichever copy runs; the copies differ only in
// vector width and FMA contraction (a few ulp).
#pragma once
#include "runtime/model/cpu_features.h"

namespace motus::ops::portable {

struct Kernels {
  void (*softmax_rows)(float* s, int rows, int cols);  // in place, rows x cols
  // Two-pass LayerNorm (mean, then centred variance) in float; x and y may alias.
  void (*layer_norm_rows)(const float* x, int rows, int C, const float* g, const float* b, float eps, float* y);
  void (*gelu_erf)(float* x, long n);   // exact-form GELU via vec_math.h fast_erf, in place
  void (*gelu_tanh)(float* x, long n);  // tanh approximation, in place
};

// The copy compiled for `isa`.
const Kernels& kernels_for(KernelIsa isa);

}  // namespace motus::ops::portable
