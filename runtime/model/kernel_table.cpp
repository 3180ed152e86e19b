#include "runtime/model/kernel_table.h"

#include <cblas.h>

#include "runtime/model/kernels_avx2.h"
#include "runtime/model/kernels_avx512.h"
#include "runtime/model/kernels_portable.h"

namespace motus::ops {

namespace {

KernelTable build() {
  KernelTable t;
  t.isa = kernel_isa();
  const portable::Kernels& p = portable::kernels_for(t.isa);
  t.softmax_rows = p.softmax_rows;
  t.gelu_erf = p.gelu_erf;
  t.gelu_tanh = p.gelu_tanh;
  t.layer_norm_rows = p.layer_norm_rows;
  if (t.isa == KernelIsa::avx2) {
    t.gemm_f32_rows = avx2::gemm_f32_rows;
    t.attention_head = avx2::attention_head;
    t.attention_head_scratch_floats = avx2::attention_head_scratch_floats;
    t.layer_norm_rows = avx2::layer_norm_rows;
  } else if (t.isa == KernelIsa::avx512) {
    t.gemm_f32_rows = avx512::gemm_f32_rows;
    t.attention_head = avx512::attention_head;
    t.attention_head_scratch_floats = avx512::attention_head_scratch_floats;
    t.layer_norm_rows = avx512::layer_norm_rows;
    if (cpu_has_avx512_bf16()) {
      t.to_bf16_pairs = avx512::to_bf16_pairs;
      t.gemm_bf16_rows = avx512::gemm_bf16_rows;
      if (amx_allowed()) {
        t.amx_enable = avx512::amx_enable;
        t.to_bf16_split = avx512::to_bf16_split;
        t.gemm_amx_block = avx512::gemm_amx_block;
      }
    }
  }
  return t;
}

std::atomic<uint64_t> g_counts[3];

}  // namespace

std::atomic<bool> g_counting_kernels{false};

const KernelTable& kernels() {
  static const KernelTable t = build();
  return t;
}

void note_kernel_slow(KernelIsa isa) { g_counts[static_cast<int>(isa)].fetch_add(1, std::memory_order_relaxed); }

void count_kernels(bool on) {
  if (on)
    for (auto& c : g_counts) c.store(0, std::memory_order_relaxed);
  g_counting_kernels.store(on, std::memory_order_relaxed);
}

KernelCounts kernel_counts() {
  KernelCounts k;
  k.generic = g_counts[static_cast<int>(KernelIsa::generic)].load(std::memory_order_relaxed);
  k.avx2 = g_counts[static_cast<int>(KernelIsa::avx2)].load(std::memory_order_relaxed);
  k.avx512 = g_counts[static_cast<int>(KernelIsa::avx512)].load(std::memory_order_relaxed);
  return k;
}

const char* blas_core_name() { return openblas_get_corename(); }

}  // namespace motus::ops
