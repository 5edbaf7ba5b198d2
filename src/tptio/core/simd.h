#pragma once
// Run-time dispatch to AVX2+FMA kernels in a baseline x86-64 build: kernels are compiled with
// TPTIO_AVX2_FN (the target attribute) where TPTIO_AVX2_DISPATCH is defined, and called only when
// cpuHasAvx2Fma(). Elsewhere (other architectures and compilers) the scalar paths run.

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define TPTIO_AVX2_DISPATCH 1
#define TPTIO_AVX2_FN __attribute__((target("avx2,fma")))
#include <immintrin.h>
#endif

namespace tptio {

/// Whether this CPU runs the TPTIO_AVX2_FN kernels (false where there are none).
inline bool cpuHasAvx2Fma() {
#ifdef TPTIO_AVX2_DISPATCH
  static const bool available = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return available;
#else
  return false;
#endif
}

}  // namespace tptio
