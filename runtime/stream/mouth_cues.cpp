#include "runtime/stream/mouth_cues.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>

namespace motus {
namespace {

constexpr int kN = 512;  // FFT size: bins of 31.25 Hz at 16 kHz

// In-place radix-2 FFT of kN points (twiddles computed once).
void fft(std::array<std::complex<float>, kN>& x) {
  static const auto tw = [] {
    std::array<std::complex<float>, kN / 2> t{};
    for (int k = 0; k < kN / 2; ++k) t[static_cast<size_t>(k)] = std::polar(1.0f, -6.2831853f * k / kN);
    return t;
  }();
  for (int i = 1, j = 0; i < kN; ++i) {
    int bit = kN >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(x[static_cast<size_t>(i)], x[static_cast<size_t>(j)]);
  }
  for (int len = 2; len <= kN; len <<= 1)
    for (int i = 0; i < kN; i += len)
      for (int k = 0; k < len / 2; ++k) {
        const std::complex<float> w = tw[static_cast<size_t>(k * (kN / len))];
        std::complex<float>& a = x[static_cast<size_t>(i + k)];
        std::complex<float>& b = x[static_cast<size_t>(i + k + len / 2)];
        const std::complex<float> v = b * w;
        b = a - v;
        a += v;
      }
}

float to_db(double p) { return 10.0f * std::log10(static_cast<float>(p) + 1e-12f); }

}  // namespace

float MouthCues::high_over_rest() const {
  const double hi = std::pow(10.0, upper_db / 10.0) + std::pow(10.0, high_db / 10.0);
  const double rest = std::pow(10.0, low_db / 10.0) + std::pow(10.0, mid_db / 10.0);
  return to_db(hi) - to_db(rest);
}

MouthCues mouth_cues(const float* w, int n) {
  n = std::min(n, kN);
  MouthCues c;
  double e = 0;
  for (int i = 0; i < n; ++i) e += static_cast<double>(w[i]) * w[i];
  c.db = to_db(e / std::max(n, 1));
  if (e <= 1e-12) return c;

  std::array<std::complex<float>, kN> x{};
  for (int i = 0; i < n; ++i) x[static_cast<size_t>(i)] = w[i] * (0.5f - 0.5f * std::cos(6.2831853f * i / (n - 1)));
  fft(x);
  double band[4] = {0, 0, 0, 0};
  const float hz = 16000.0f / kN;
  for (int k = 1; k < kN / 2; ++k) {
    const float f = k * hz;
    const double p = std::norm(x[static_cast<size_t>(k)]);
    if (f >= 80 && f < 400) band[0] += p;
    else if (f >= 400 && f < 2500) band[1] += p;
    else if (f >= 2500 && f < 4000) band[2] += p;
    else if (f >= 4000 && f < 7800) band[3] += p;
  }
  // Per sample of the window, as the level is.
  const double norm = 1.0 / (static_cast<double>(n) * n * 0.375);
  c.low_db = to_db(band[0] * norm);
  c.mid_db = to_db(band[1] * norm);
  c.upper_db = to_db(band[2] * norm);
  c.high_db = to_db(band[3] * norm);

  return c;
}

}  // namespace motus
