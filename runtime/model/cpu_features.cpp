#include "runtime/model/cpu_features.h"

#include <cstdlib>
#include <cstring>

#include "runtime/error.h"

namespace motus::ops {

namespace {
bool isa_is(const char* name) {
  const char* v = std::getenv("MOTUS_ISA");
  return v && std::strcmp(v, name) == 0;
}
bool forced_generic() { return isa_is("generic"); }
bool capped_at_avx2() { return isa_is("avx2"); }
}  // namespace

bool cpu_has_avx512() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool ok = !forced_generic() && !capped_at_avx2() && __builtin_cpu_supports("avx512f") &&
                         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw") &&
                         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("fma");
  return ok;
#else
  return false;
#endif
}

bool cpu_has_avx2() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool ok = !forced_generic() && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
#else
  return false;
#endif
}

KernelIsa kernel_isa() {
  if (cpu_has_avx512()) return KernelIsa::avx512;
  if (cpu_has_avx2()) return KernelIsa::avx2;
  return KernelIsa::generic;
}

const char* kernel_isa_name(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::avx512: return "avx512";
    case KernelIsa::avx2: return "avx2";
    default: return "generic";
  }
}

std::string requested_isa() {
  for (const char* n : {"generic", "avx2", "avx512"})
    if (isa_is(n)) return n;
  return "";
}

bool cpu_has_avx512_bf16() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool ok = cpu_has_avx512() && __builtin_cpu_supports("avx512bf16");
  return ok;
#else
  return false;
#endif
}

bool amx_allowed() { return !isa_is("avx512"); }

std::string cpu_isa_summary() {
  if (!cpu_has_avx512()) {
    if (forced_generic()) return "generic (MOTUS_ISA=generic)";
    if (cpu_has_avx2()) return capped_at_avx2() ? "avx2 + fma (MOTUS_ISA=avx2)" : "avx2 + fma (no AVX-512)";
    return "generic (no AVX2 / FMA)";
  }
  if (!cpu_has_avx512_bf16()) return "avx512 (no avx512_bf16)";
  return amx_allowed() ? "avx512 + avx512_bf16 (+ AMX if the kernel grants it)" : "avx512 + avx512_bf16 (AMX off: MOTUS_ISA=avx512)";
}

Precision parse_precision(const std::string& s, const std::string& what) {
  if (s == "fp32") return Precision::fp32;
  if (s == "bf16") return Precision::bf16;
  throw ArgumentError(what, ": unknown precision '" + s + "' (fp32|bf16)");
}

const char* precision_name(Precision p) { return p == Precision::bf16 ? "bf16" : "fp32"; }

}  // namespace motus::ops
