// Linear layers repacked once at load time for the engine's own AVX-512 kernels: output
// columns in panels of kPanel, each panel stored k-major so the micro-kernel streams it with
// aligned vector loads. Several layers that read the same input (q|k|v, k|v) become one packed
// matrix with their outputs side by side, so a projection is one pass over the input.
// The same panels feed the AVX2 + FMA kernels on CPUs without AVX-512 (kernels_avx2.h); without
// either (or with MOTUS_ISA=generic) the same calls run on serial OpenBLAS.
#pragma once
#include <cstdint>
#include <initializer_list>
#include <vector>

#include "runtime/model/cpu_features.h"
#include "runtime/model/model.h"
#include "runtime/model/ops.h"

namespace motus::ops {

constexpr int kPanel = 64;    // output columns per panel (4 zmm)
constexpr int kRowBlock = 48;  // rows per task: 8 micro-tiles of 6
constexpr int kAmxRows = 32;   // rows per AMX task: 2 tiles of 16

struct PackedLinear {
  int in = 0, out = 0;
  std::vector<LinearW> parts;        // the original layers (fallback path), outputs in this order
  std::vector<float> bias;           // out rounded up to kPanel, zeros where a part has none
  std::vector<float> panels;         // fp32: [panel][in][kPanel]
  std::vector<uint16_t> panels_bf16;  // bf16 pairs: [panel][ceil(in/2)][kPanel][2], empty until pack_bf16()

  PackedLinear() = default;
  PackedLinear(std::initializer_list<LinearW> layers);
  int panel_count() const { return (out + kPanel - 1) / kPanel; }
  int pairs() const { return ((in + 1) / 2 + 15) / 16 * 16; }  // padded for AMX tiles
  void pack_bf16();  // idempotent
};

enum class Epilogue { none, gelu };

// y[M, out] = x[M, in] W^T + b (+ r[M, out] if r) (then GELU if ep == gelu).
// y may alias r (same stride). Bitwise independent of the thread count.
void linear(OpContext& ctx, const PackedLinear& l, const float* x, int M, int ldx, float* y, int ldy,
            const float* r = nullptr, int ldr = 0, Epilogue ep = Epilogue::none, Precision p = Precision::fp32);

// Per-worker scratch floats the bf16 path needs for inputs of up to `max_in` columns.
long linear_scratch_floats(int max_in);

}  // namespace motus::ops
