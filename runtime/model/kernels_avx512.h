// The engine's own AVX-512 kernels (kernels_avx512.cpp, compiled with target attributes and
// called only after cpu_features.h says the CPU has the instructions).
#pragma once
#include <cstdint>

namespace motus::ops::avx512 {

// Epilogue of a GEMM tile: y = acc + bias (+ r) (then GELU), written for `cols` (<= 64) columns.
struct Epi {
  const float* bias = nullptr;  // 64 floats at the panel's first column
  const float* r = nullptr;     // residual at (row 0, panel column 0) or null
  long ldr = 0;
  float* y = nullptr;           // output at (row 0, panel column 0)
  long ldy = 0;
  int cols = 64;
  bool gelu = false;
};

// Rows [0, rows) of x (stride ldx) times one fp32 panel (K x 64).
void gemm_f32_rows(const float* x, long ldx, int rows, const float* panel, int K, const Epi& e);
// The same with bf16 operands: a holds rows of K2 = ceil(K/2) bf16 pairs (stride lda words), the
// panel K2 x 64 x 2 bf16.
void gemm_bf16_rows(const uint32_t* a, long lda, int rows, const uint16_t* panel, int K2, const Epi& e);
// x (rows x K, stride ldx) to bf16 pairs, rounding to nearest even; words [ceil(K/2), K2) and
// rows [rows, pad_rows) are zero.
void to_bf16_pairs(const float* x, long ldx, int rows, int K, uint32_t* a, long lda, int K2, int pad_rows);

// AMX (tdpbf16ps): rows <= 32 of `a` (32 rows present, zero-padded; K2 a multiple of 16) times a
// bf16 panel; c is 32 x 64 floats of scratch. Needs amx_enable() to have succeeded. Each row of
// `a` holds K2 words of the high bf16 part then K2 of the low part (x ~ hi + lo, to_bf16_split),
// and both are multiplied: near-fp32 activations, bf16 weights.
void gemm_amx_block(const uint32_t* a, long lda, int rows, const uint16_t* panel, int K2, float* c, const Epi& e);
// x to hi + lo bf16 pairs: row r = [hi: K2 words][lo: K2 words], padding as to_bf16_pairs.
void to_bf16_split(const float* x, long ldx, int rows, int K, uint32_t* a, long lda, int K2, int pad_rows);
// Asks the kernel for the AMX tile state (once per process); false if refused or absent.
bool amx_enable();

// softmax(q k^T * scale) v for one head: q Lq x dh (stride ldq), k / v Lk x dh, out Lq x dh.
// dh <= 64. scratch: attention_head_scratch_floats(Lk, dh).
void attention_head(const float* q, long ldq, int Lq, const float* k, long ldk, const float* v, long ldv, int Lk,
                    int dh, float scale, float* out, long ldo, float* scratch);
long attention_head_scratch_floats(int Lk, int dh);

// Row-wise LayerNorm (x and y may alias), same two-pass arithmetic as the portable kernel.
void layer_norm_rows(const float* x, int rows, int C, const float* g, const float* b, float eps, float* y);

}  // namespace motus::ops::avx512
