// The model kernels this process runs, chosen once (on first use) from cpuid under MOTUS_ISA
// (cpu_features.h). Every op takes its kernel from here, so the cap holds for every loop that
// was compiled for a wider ISA, and no op repeats the choice.
#pragma once
#include <atomic>
#include <cstdint>

#include "runtime/model/cpu_features.h"
#include "runtime/model/kernels_avx512.h"

namespace motus::ops {

struct KernelTable {
  KernelIsa isa = KernelIsa::generic;
  // The packed fp32 GEMM and the fused attention head (kernels_avx512.h / kernels_avx2.h); null
  // on generic, where linear and attention run serial OpenBLAS with the portable loops below.
  void (*gemm_f32_rows)(const float* x, long ldx, int rows, const float* panel, int K, const avx512::Epi& e) = nullptr;
  void (*attention_head)(const float* q, long ldq, int Lq, const float* k, long ldk, const float* v, long ldv, int Lk,
                         int dh, float scale, float* out, long ldo, float* scratch) = nullptr;
  long (*attention_head_scratch_floats)(int Lk, int dh) = nullptr;
  // Row-wise LayerNorm: the ISA's own kernel, or the portable loop on generic.
  void (*layer_norm_rows)(const float* x, int rows, int C, const float* g, const float* b, float eps, float* y) = nullptr;
  // The portable loops (kernels_portable.h) in the copy compiled for `isa`: the OpenBLAS
  // path's softmax (also wide heads, dh > 64) and GELU.
  void (*softmax_rows)(float* s, int rows, int cols) = nullptr;
  void (*gelu_erf)(float* x, long n) = nullptr;
  void (*gelu_tanh)(float* x, long n) = nullptr;
  // bf16 operands (AVX512_BF16 under an avx512 cap); null otherwise.
  void (*to_bf16_pairs)(const float* x, long ldx, int rows, int K, uint32_t* a, long lda, int K2, int pad_rows) = nullptr;
  void (*gemm_bf16_rows)(const uint32_t* a, long lda, int rows, const uint16_t* panel, int K2,
                         const avx512::Epi& e) = nullptr;
  // AMX tiles: null unless bf16 is present and MOTUS_ISA leaves AMX allowed; amx_enable() still
  // asks the OS (on first bf16 use) and may refuse.
  bool (*amx_enable)() = nullptr;
  void (*to_bf16_split)(const float* x, long ldx, int rows, int K, uint32_t* a, long lda, int K2, int pad_rows) = nullptr;
  void (*gemm_amx_block)(const uint32_t* a, long lda, int rows, const uint16_t* panel, int K2, float* c,
                         const avx512::Epi& e) = nullptr;
};

const KernelTable& kernels();

// Test hook: how many calls each ISA's compiled code has taken, counted only while counting is
// on (the kernels otherwise pay one relaxed load), so a test can show that a capped run never
// entered a wider ISA's code. Calls into OpenBLAS are not counted: OpenBLAS picks its own
// kernels at load time (OPENBLAS_CORETYPE caps it; blas_core_name() says which it picked).
struct KernelCounts {
  uint64_t generic = 0, avx2 = 0, avx512 = 0;
};
void count_kernels(bool on);  // on: also zeroes the counts
KernelCounts kernel_counts();
const char* blas_core_name();

// Called at the entry of every table kernel.
void note_kernel_slow(KernelIsa isa);
extern std::atomic<bool> g_counting_kernels;
inline void note_kernel(KernelIsa isa) {
  if (__builtin_expect(g_counting_kernels.load(std::memory_order_relaxed), 0)) note_kernel_slow(isa);
}

}  // namespace motus::ops
