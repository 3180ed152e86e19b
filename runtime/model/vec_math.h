// Branch-free float math that the compiler vectorises inside the kernels' loops (std::exp and
// std::erf do not vectorise without fast-math). Accuracy is a few ulp for exp and ~2e-7
// absolute for erf, well inside the 1e-4 parity budget against PyTorch.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>

namespace motus::ops {

// e^x via 2^(x log2 e) = 2^n * 2^f, n = round, |f| <= 0.5, 2^f by a degree-6 polynomial.
inline float fast_exp(float x) {
  x = x < -87.3f ? -87.3f : (x > 88.7f ? 88.7f : x);
  const float t = x * 1.44269504088896341f;
  const float n = std::nearbyint(t);
  const float f = t - n;
  // Minimax-style Taylor coefficients of 2^f on [-0.5, 0.5].
  float p = 1.5403530393381606e-4f;
  p = p * f + 1.3333558146428443e-3f;
  p = p * f + 9.6181291076284772e-3f;
  p = p * f + 5.5504108664821580e-2f;
  p = p * f + 2.4022650695910071e-1f;
  p = p * f + 6.9314718055994531e-1f;
  p = p * f + 1.0f;
  int32_t bits;
  std::memcpy(&bits, &p, 4);
  bits += static_cast<int32_t>(n) << 23;
  float r;
  std::memcpy(&r, &bits, 4);
  return r;
}

// erf(x), Abramowitz & Stegun 7.1.26 refined: 1 - poly(t) e^{-x^2}, t = 1 / (1 + p|x|).
inline float fast_erf(float x) {
  const float ax = std::fabs(x);
  const float t = 1.0f / (1.0f + 0.3275911f * ax);
  float y = 1.061405429f;
  y = y * t - 1.453152027f;
  y = y * t + 1.421413741f;
  y = y * t - 0.284496736f;
  y = y * t + 0.254829592f;
  y = 1.0f - y * t * fast_exp(-ax * ax);
  return std::copysign(y, x);
}

}  // namespace motus::ops
