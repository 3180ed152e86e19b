// Diffusion schedule and reverse steps (training/EXPORT.md "Diffusion and samplers"). The
// sampler is separate from the denoiser: the Generator writes the loop, guidance and clamps.
#pragma once
#include <vector>

namespace motus {

struct Schedule {
  std::vector<double> alphas_cumprod;  // ᾱ_t, t = 0..N-1, computed in double
  static Schedule cosine(int steps, double s);
  int steps() const { return static_cast<int>(alphas_cumprod.size()); }
};

// Respaced step indices, ascending: sorted unique round-half-even(k (N-1)/(n-1)), k < n.
// Throws InputError unless 1 <= n <= N.
std::vector<int> respaced_timesteps(int N, int n);
// Same into out[0..n), returning the count; no allocation (for the sampling loop).
int respaced_timesteps_into(int N, int n, int* out);

// DDIM, eta = 0: x_prev = sqrt(ab') x0 + sqrt(1-ab') (x_t - sqrt(ab) x0) / sqrt(1-ab).
void ddim_step(const float* x_t, const float* x0, long n, double ab, double ab_prev, float* x_prev);
// DDPM posterior of the (respaced) chain with fixed-small variance; z is N(0, I) noise.
void ddpm_step(const float* x_t, const float* x0, const float* z, long n, double ab, double ab_prev, float* x_prev);
// Inpainting clamp, per element where mask = 1: x = sqrt(ab) known + sqrt(1-ab) eps.
void clamp_known(float* x, const float* known, const float* mask, const float* eps, long n, double ab);

}  // namespace motus
