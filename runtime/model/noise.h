// Counter-based Gaussian noise: sample i of stream s under seed k is a pure function of
// (k, s, i), so noise never depends on thread count, batch composition or call order.
// Definition (for re-implementing it elsewhere): u = splitmix64(k ^ splitmix64(s * 2^32 + i/2)),
// u1 = ((u >> 40) + 0.5) / 2^24, u2 = ((u & 0xffffff) + 0.5) / 2^24; Box-Muller:
// r = sqrt(-2 ln u1), sample = r cos(2π u2) for even i, r sin(2π u2) for odd i.
// Streams: 0 = x_T, 1 + 2k = DDPM noise of step k, 2 + 2k = inpainting noise of step k.
#pragma once
#include <cmath>
#include <cstdint>

namespace motus {

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Fills out[0..n) with stream `stream` of seed `seed`.
inline void gaussian_noise(uint64_t seed, uint64_t stream, float* out, long n) {
  for (long i = 0; i < n; i += 2) {
    const uint64_t u = splitmix64(seed ^ splitmix64((stream << 32) + static_cast<uint64_t>(i / 2)));
    const double u1 = (static_cast<double>(u >> 40) + 0.5) / 16777216.0;
    const double u2 = (static_cast<double>(u & 0xffffff) + 0.5) / 16777216.0;
    const double r = std::sqrt(-2.0 * std::log(u1)), th = 6.283185307179586 * u2;
    out[i] = static_cast<float>(r * std::cos(th));
    if (i + 1 < n) out[i + 1] = static_cast<float>(r * std::sin(th));
  }
}

}  // namespace motus
