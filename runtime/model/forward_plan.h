// One forward of the denoiser as a list of its heavy ops, in the order the graph issues them
// (graph.cpp): every matrix product (packed linear) and every attention, with its shape. The FLOP
// counts (Model::flops_per_forward, the generator's GFLOP/s), the bench's OpenBLAS baseline over
// the same shapes, and the test that checks the graph really issues these ops all read it from
// here, so they cannot drift apart from each other.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/model/model.h"

namespace motus {

struct MatmulShape {
  const char* stage;  // the graph stage that issues it (style, time, motion, audio, fuse, output)
  int M, K, N;        // y[M,N] = x[M,K] W[N,K]^T
  int count;          // how many times per forward
  double flops() const { return 2.0 * M * K * N * count; }
};

struct AttentionShape {
  const char* stage;
  int batch, heads, head_dim, Lq, Lk;
  // q k^T and the weighted sum of v: two products of Lq x Lk x head_dim per head.
  double flops() const { return 4.0 * batch * heads * static_cast<double>(Lq) * Lk * head_dim; }
};

struct ForwardPlan {
  std::vector<MatmulShape> matmuls;
  std::vector<AttentionShape> attentions;
  double matmul_flops() const;
  double attention_flops() const;
  double flops() const { return matmul_flops() + attention_flops(); }
};

// `batch` sequences of `frames` frames; `inpainting`: with known context (two more products).
// `heavy_only`: without the per-window token products (style and time, M = batch), which are
// noise next to the rest and which the FLOP figures have always left out.
ForwardPlan plan_forward(const ModelConfig& c, int batch, int frames, bool inpainting = false, bool heavy_only = true);

// The same plan's FLOPs without building it (no allocation: the generator asks per call).
double forward_flops(const ModelConfig& c, int batch, int frames, bool inpainting = false, bool heavy_only = true);

}  // namespace motus
