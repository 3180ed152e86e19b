// Elementwise helpers compiled for AVX-512, AVX2 and baseline x86-64, one picked from cpuid at
// run time. ELF (Linux) does that with GCC's target_clones (an ifunc resolver); PE/COFF (Windows)
// has no ifunc, so there the same three copies are named functions and the first call picks one
// with the same order of checks. Use: MOTUS_CLONED_FN(void, f, (float* x, long n), (x, n)) { ... }
#pragma once

#ifdef _WIN32
#define MOTUS_CLONED_FN(ret, name, params, args)                                                     \
  static inline __attribute__((always_inline)) ret name##_body params;                              \
  __attribute__((target("avx512f"))) static ret name##_avx512f params { return name##_body args; } \
  __attribute__((target("avx2"))) static ret name##_avx2 params { return name##_body args; }       \
  static ret name##_default params { return name##_body args; }                                     \
  ret name params {                                                                                  \
    static ret(*const pick) params = __builtin_cpu_supports("avx512f") ? name##_avx512f              \
                                     : __builtin_cpu_supports("avx2")  ? name##_avx2                 \
                                                                       : name##_default;             \
    return pick args;                                                                                \
  }                                                                                                  \
  static inline __attribute__((always_inline)) ret name##_body params
#else
#define MOTUS_CLONED_FN(ret, name, params, args) \
  __attribute__((target_clones("avx512f", "avx2", "default"))) ret name params
#endif
