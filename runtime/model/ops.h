// Kernels of the MMoFusion graph. Each is a plain function over row-major float buffers that
// splits its work over the pool in tiles whose size never depends on the thread count, so a
// forward gives bitwise the same numbers with 1 or N threads. Per-worker scratch (attention
// scores) comes from OpContext::scratch, planned at init.
#pragma once
#include <vector>

#include "runtime/arena.h"
#include "runtime/thread_pool.h"

namespace motus::ops {

// A heavy op as it ran, for checking a forward against its plan (forward_plan.h): a packed
// matrix product y[M,N] = x[M,K] W[N,K]^T, or an attention over B x H heads.
struct OpRecord {
  bool attention = false;
  int M = 0, K = 0, N = 0;
  int B = 0, H = 0, dh = 0, Lq = 0, Lk = 0;
};

struct OpContext {
  ThreadPool& pool;
  std::vector<Arena>& scratch;  // one per worker, each at least attention_scratch_floats()
  // When set, the packed linears and the attentions append what they run (on the calling
  // thread, before the work is split). Off in the steady state: it allocates.
  std::vector<OpRecord>* trace = nullptr;
};

// Makes BLAS single-threaded: motus drives the threads. Needed even though CMake links the serial
// OpenBLAS, because the dynamic loader may bind cblas_* to the pthread build (libblas.so.3 pulled
// in by OpenCV/Ceres), which would otherwise spawn its own threads inside every worker.
void init_blas();

// y[M,N] = x[M,K] * w[N,K]^T (+ b[N]) (+ y if accumulate). w is PyTorch's Linear layout.
// ldx / ldy are the row strides of x and y (>= K and >= N), so a linear can write one slice of
// a concatenation in place.
void linear(OpContext& ctx, const float* x, int M, int K, int ldx, const float* w, const float* b, int N, float* y,
            int ldy, bool accumulate = false);

// Row-wise LayerNorm over the last dimension C: y = (x - mean) / sqrt(var + eps) * g + b.
// x and y may alias.
void layer_norm(OpContext& ctx, const float* x, int rows, int C, const float* g, const float* b, float eps, float* y);

// Exact GELU (erf form, PyTorch's default) in place; tanh approximation if `tanh_approx`.
void gelu(OpContext& ctx, float* x, long n, bool tanh_approx = false);

// Multi-head attention for a batch of B sequences: q is B x Lq x (H*dh) with row stride ldq,
// k / v are B x Lk x (H*dh) with strides ldk / ldv; out is B x Lq x (H*dh), stride ldo.
// softmax(q k^T / sqrt(dh)) v per head; no mask (every token attends to every token).
void attention(OpContext& ctx, int B, int H, int dh, const float* q, int Lq, int ldq, const float* k, const float* v,
               int Lk, int ldk, int ldv, float* out, int ldo);
long attention_scratch_floats(int Lq, int Lk);

// Rotary position embedding, angles tabulated once per model: for position p and pair
// i < C/2, theta = p * base^(-2(i mod P/2)/P), computed in float32 as the PyTorch twin does.
// P = period (0: C, the plain rotary); a widened model repeats its narrow parent's frequencies.
struct RotaryTable {
  int max_len = 0, C = 0;
  std::vector<float> cos, sin;  // max_len x C/2
  RotaryTable() = default;
  RotaryTable(int max_len, int C, float base, int period = 0);
};
// In place on x (B x L x C, row stride ld), token p rotated by angle row p: pairs (x[2i], x[2i+1])
// if `interleaved` (the model's layout), else (x[i], x[i + C/2]).
void rotary(OpContext& ctx, const RotaryTable& table, float* x, int B, int L, int ld, bool interleaved = true);

}  // namespace motus::ops
