// Coefficients are formed in double and applied in float32, in the same order of operations
// as the PyTorch twin (python scalars times float32 tensors), so step() agrees to ~1 ulp.
#include "runtime/model/sampler.h"

#include <algorithm>
#include <cfenv>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include "runtime/error.h"

namespace motus {

Schedule Schedule::cosine(int steps, double s) {
  Schedule sc;
  auto f = [&](double u) {
    const double c = std::cos((u / steps + s) / (1 + s) * M_PI / 2);
    return c * c;
  };
  double prod = 1.0;
  for (int i = 0; i < steps; ++i) {
    const double beta = std::min(1 - f(i + 1) / f(i), 0.999);
    prod *= 1.0 - beta;
    sc.alphas_cumprod.push_back(prod);
  }
  return sc;
}

int respaced_timesteps_into(int N, int n, int* ts) {
  if (n < 1 || n > N)
    throw InputError("sampler", "steps must be in 1.." + std::to_string(N) + ", got " + std::to_string(n));
  if (n == 1) {
    ts[0] = N - 1;
    return 1;
  }
  // Python's round() is half-to-even, which is nearbyint in the default rounding mode.
  for (int k = 0; k < n; ++k) ts[k] = static_cast<int>(std::nearbyint(static_cast<double>(k) * (N - 1) / (n - 1)));
  std::sort(ts, ts + n);
  return static_cast<int>(std::unique(ts, ts + n) - ts);
}

std::vector<int> respaced_timesteps(int N, int n) {
  std::vector<int> ts(std::max(n, 1));
  ts.resize(respaced_timesteps_into(N, n, ts.data()));
  return ts;
}

void ddim_step(const float* x_t, const float* x0, long n, double ab, double ab_prev, float* x_prev) {
  const float sab = static_cast<float>(std::sqrt(ab)), s1ab = static_cast<float>(std::sqrt(1 - ab));
  const float sabp = static_cast<float>(std::sqrt(ab_prev));
  const float c = static_cast<float>(std::sqrt(std::max(1 - ab_prev, 0.0)));
  for (long i = 0; i < n; ++i) {
    const float eps = (x_t[i] - sab * x0[i]) / s1ab;
    x_prev[i] = sabp * x0[i] + c * eps;
  }
}

void ddpm_step(const float* x_t, const float* x0, const float* z, long n, double ab, double ab_prev, float* x_prev) {
  const double beta = 1 - ab / ab_prev;
  const float c0 = static_cast<float>(std::sqrt(ab_prev) * beta / (1 - ab));
  const float ct = static_cast<float>(std::sqrt(1 - beta) * (1 - ab_prev) / (1 - ab));
  const float sd = static_cast<float>(std::sqrt(beta * (1 - ab_prev) / (1 - ab)));
  for (long i = 0; i < n; ++i) x_prev[i] = c0 * x0[i] + ct * x_t[i] + sd * z[i];
}

void clamp_known(float* x, const float* known, const float* mask, const float* eps, long n, double ab) {
  const float sab = static_cast<float>(std::sqrt(ab)), s1ab = static_cast<float>(std::sqrt(1 - ab));
  for (long i = 0; i < n; ++i)
    if (mask[i] != 0.0f) x[i] = sab * known[i] + s1ab * eps[i];
}

DiffusionSampler::DiffusionSampler(Schedule schedule) : schedule_(std::move(schedule)) {
  timesteps_.reserve(schedule_.steps());
}

void DiffusionSampler::set_timesteps(Sampler kind, int steps) {
  kind_ = kind;
  timesteps_.resize(schedule_.steps());  // within the reserve: no allocation
  timesteps_.resize(respaced_timesteps_into(schedule_.steps(), steps, timesteps_.data()));
  std::reverse(timesteps_.begin(), timesteps_.end());
}

void DiffusionSampler::add_noise(int k, const float* x0, const float* eps, const float* mask, float* x, long n) const {
  clamp_known(x, x0, mask, eps, n, alpha_bar(k));
}

void DiffusionSampler::x0_from_v(int k, const float* x_t, const float* v, float* x0, long n) const {
  const double ab = alpha_bar(k);
  const float sab = static_cast<float>(std::sqrt(ab)), s1ab = static_cast<float>(std::sqrt(1.0 - ab));
  for (long e = 0; e < n; ++e) x0[e] = sab * x_t[e] - s1ab * v[e];
}

void DiffusionSampler::step(int k, const float* x0, const float* z, float* x, long n) const {
  if (k + 1 >= count()) {
    std::memcpy(x, x0, sizeof(float) * n);
    return;
  }
  const double ab = alpha_bar(k), ab_prev = alpha_bar(k + 1);
  if (kind_ == Sampler::Ddim)
    ddim_step(x, x0, n, ab, ab_prev, x);
  else
    ddpm_step(x, x0, z, n, ab, ab_prev, x);
}

}  // namespace motus
