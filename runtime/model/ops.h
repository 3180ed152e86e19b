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

// The small ops below run on the calling thread: a few hundred to a few thousand values, where
// splitting would cost more than it saves.

// SiLU x / (1 + e^-x) in place (std::exp, as the twin's float32 torch.sigmoid path).
void silu(float* x, long n);
// y = y + g * (a - y) per row of C columns (g a per-column gate), rows x C.
void lerp_rows(float* y, const float* a, const float* g, int rows, int C);

// One input row through a linear layer in PyTorch's layout (w N x K): y[j] = b[j] + sum_i
// w[j][i] x[i], summed from the bias in index order.
void linear_row(const float* w, const float* b, int N, int K, const float* x, float* y);

// Sinusoidal timestep embedding, interleaved: out[b][2i] = sin(t_b f_i), out[b][2i+1] = cos(t_b f_i),
// f_i = exp(2i * -ln(10000) / d), in float32 steps as the twin (ops_embed.cpp).
void timestep_embedding(const float* t, int B, int d, float* out);
// Style as an outer product: out[b][i Ee + j] = identity_emb[identity[b]][i] * emotion_emb[emotion[b]][j]
// * keep[b] (keep 0: guidance's unconditional style).
void style_matrix(const float* identity_emb, int Ei, const int* identity, const float* emotion_emb, int Ee,
                  const int* emotion, const float* keep, int B, float* out);

// Convolution along time per column (depthwise): y[f][c] = b[c] + sum_q w[c][q] x[f + q - k/2][c],
// frames clamped to [0, T) (PyTorch's padding_mode "replicate"), taps summed in order. x, y
// T x C; w C x k as PyTorch stores it; the transposed taps come from `arena` (ops_conv.cpp).
void conv_time(const float* x, int T, int C, const float* w, const float* b, int k, float* y, Arena& arena);

// Batch rows that would compute identical results, computed once. same(b, f) says row b may take
// row f's result (f < b, f already one of the unique rows). Returns U; first[0..U) are the rows
// to compute, ascending, and slot[b] <= b is b's index among them.
template <class Same>
int unique_rows(int B, int* slot, int* first, Same&& same) {
  int U = 0;
  for (int b = 0; b < B; ++b) {
    slot[b] = -1;
    for (int u = 0; u < U && slot[b] < 0; ++u)
      if (same(b, first[u])) slot[b] = u;
    if (slot[b] < 0) {
      slot[b] = U;
      first[U++] = b;
    }
  }
  return U;
}
// Rows [0, U) of x hold the unique rows' results (row_floats each): spreads them to rows
// [0, B) by slot. Every op is row-independent, so the copies are bit-identical (ops_batch.cpp).
void spread_rows(float* x, const int* slot, int B, size_t row_floats);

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
