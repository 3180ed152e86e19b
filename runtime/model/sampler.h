// Diffusion schedule and reverse steps (training/EXPORT.md "Diffusion and samplers"). The
// sampler is separate from the denoiser: DiffusionSampler owns the chain's timesteps and the
// arithmetic of one step; the Generator owns the loop around it (noise, guidance, the model).
#pragma once
#include <vector>

#include "runtime/model/sampler_options.h"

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

// A respaced reverse chain: the timesteps it visits, largest first, and what the loop does at
// step k of them (k = 0 .. count()-1). Every loop has the same shape, whatever the sampler:
//
//   for k:  [clamp the known elements: add_noise(k, ...)]
//           x0 = the denoiser's estimate at timestep(k) (x0_from_v for v-prediction models),
//                guidance applied;  <- a further term on x0 (retrieved capture, #32) enters here
//           step(k, x0, z, x)      (z: N(0, I) noise when draws_noise(k), else unused)
//
// set_timesteps allocates nothing (the constructor reserves the full chain), so one sampler
// serves every call of a Generator in its steady state.
class DiffusionSampler {
 public:
  explicit DiffusionSampler(Schedule schedule);
  // Throws InputError unless 1 <= steps <= the schedule's steps.
  void set_timesteps(Sampler kind, int steps);
  int count() const { return static_cast<int>(timesteps_.size()); }
  int timestep(int k) const { return timesteps_[k]; }
  double alpha_bar(int k) const { return schedule_.alphas_cumprod[timesteps_[k]]; }
  // Whether step(k) reads z: DDPM, except on the last step (which returns x0 itself).
  bool draws_noise(int k) const { return kind_ == Sampler::Ddpm && k + 1 < count(); }
  // The forward process q(x_t | x0) at timestep(k), where mask = 1: x = sqrt(ab) x0 + sqrt(1-ab) eps.
  void add_noise(int k, const float* x0, const float* eps, const float* mask, float* x, long n) const;
  // x0 from a v-prediction at timestep(k): x0 = sqrt(ab) x_t - sqrt(1-ab) v (in place: v may be x0).
  void x0_from_v(int k, const float* x_t, const float* v, float* x0, long n) const;
  // x (= x_t on entry) becomes x at the next timestep, or x0 after the last one.
  void step(int k, const float* x0, const float* z, float* x, long n) const;

 private:
  Schedule schedule_;
  Sampler kind_ = Sampler::Ddim;
  std::vector<int> timesteps_;
};

}  // namespace motus
