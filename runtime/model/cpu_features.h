// Which instruction sets the model kernels may use on this CPU, decided once at run time
// (cpuid through the compiler's builtins; nothing is compiled with -march). MOTUS_ISA=generic
// in the environment forces the portable OpenBLAS path, MOTUS_ISA=avx512 keeps AMX off (bf16
// then runs on vdpbf16ps), so every path can be tested on one machine.
#pragma once
#include <string>

namespace motus::ops {

bool cpu_has_avx512();       // AVX-512 F/DQ/BW/VL + FMA: the fp32 kernels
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
