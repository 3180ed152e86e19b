// Which instruction sets the model kernels may use on this CPU, decided once at run time
// (cpuid through the compiler's builtins; nothing is compiled with -march). MOTUS_ISA in the
// environment caps it, so every path can be tested on one machine: generic = the portable
// OpenBLAS path, avx2 = the AVX2 + FMA kernels, avx512 = AVX-512 with AMX off (bf16 then runs
// on vdpbf16ps).
#pragma once
#include <string>

namespace motus::ops {

bool cpu_has_avx512();       // AVX-512 F/DQ/BW/VL + FMA: the fp32 kernels
bool cpu_has_avx2();         // AVX2 + FMA: the fp32 kernels of CPUs without AVX-512

// The kernels linear, attention and layer norm run: the best the CPU has, under MOTUS_ISA. The
// ops take their kernels from the table built from this (kernel_table.h), never from cpuid.
enum class KernelIsa { generic, avx2, avx512 };
KernelIsa kernel_isa();
const char* kernel_isa_name(KernelIsa isa);  // "generic", "avx2", "avx512"
// What MOTUS_ISA asks for ("" when unset or unknown), for tests that force each path.
std::string requested_isa();
bool cpu_has_avx512_bf16();  // the above + AVX512_BF16 (vdpbf16ps): the bf16 kernels
bool amx_allowed();          // false under MOTUS_ISA=avx512 (AMX itself: kernels_avx512.h amx_enable)
std::string cpu_isa_summary();  // e.g. "avx512 + avx512_bf16", for bench output

// Arithmetic of the matrix products: fp32 (exact path) or bf16 weights and activations with
// fp32 accumulation (where the CPU has AVX512_BF16).
enum class Precision { fp32, bf16 };
// "fp32" / "bf16"; throws InputError(what, ...) for anything else.
Precision parse_precision(const std::string& s, const std::string& what = "precision");
const char* precision_name(Precision p);

}  // namespace motus::ops
