#include "runtime/stream/features_dsp.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>

namespace motus::features_detail {
namespace {

// FFTW's planner is not thread-safe; execution on a plan's own arrays is. FFTW_ESTIMATE keeps
// plans deterministic (FFTW_MEASURE may pick different algorithms per run, changing low bits,
// and the CLI and the Python binding must agree exactly).
std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

double hz_to_mel(double f) {
  const double f_sp = 200.0 / 3.0, min_log_hz = 1000.0, min_log_mel = min_log_hz / f_sp;
  const double logstep = std::log(6.4) / 27.0;
  return f >= min_log_hz ? min_log_mel + std::log(f / min_log_hz) / logstep : f / f_sp;
}

double mel_to_hz(double m) {
  const double f_sp = 200.0 / 3.0, min_log_hz = 1000.0, min_log_mel = min_log_hz / f_sp;
  const double logstep = std::log(6.4) / 27.0;
  return m >= min_log_mel ? min_log_hz * std::exp(logstep * (m - min_log_mel)) : f_sp * m;
}

}  // namespace

MelBank make_mel_bank(int bands, int fft, double rate, double fmin, double fmax) {
  const int bins = fft / 2 + 1;
  std::vector<double> mel_f(bands + 2);
  const double lo = hz_to_mel(fmin), hi = hz_to_mel(fmax);
  for (int i = 0; i < bands + 2; ++i) mel_f[i] = mel_to_hz(lo + (hi - lo) * i / (bands + 1));
  MelBank bank;
  bank.first.resize(bands);
  bank.weights.resize(bands);
  for (int m = 0; m < bands; ++m) {
    const double enorm = 2.0 / (mel_f[m + 2] - mel_f[m]);
    int first = -1;
    std::vector<double> w;
    for (int k = 0; k < bins; ++k) {
      const double f = rate * 0.5 * k / (bins - 1);
      const double lower = (f - mel_f[m]) / (mel_f[m + 1] - mel_f[m]);
      const double upper = (mel_f[m + 2] - f) / (mel_f[m + 2] - mel_f[m + 1]);
      const double v = std::max(0.0, std::min(lower, upper)) * enorm;
      if (v > 0) {
        if (first < 0) first = k;
        w.resize(k - first + 1, 0.0);
        w[k - first] = v;
      }
    }
    bank.first[m] = std::max(first, 0);
    bank.weights[m] = std::move(w);
  }
  return bank;
}

std::vector<double> make_dct_ortho(int coeffs, int inputs) {
  std::vector<double> d(static_cast<size_t>(coeffs) * inputs);
  for (int j = 0; j < coeffs; ++j) {
    const double scale = j == 0 ? std::sqrt(1.0 / inputs) : std::sqrt(2.0 / inputs);
    for (int m = 0; m < inputs; ++m) d[j * inputs + m] = scale * std::cos(M_PI * j * (2 * m + 1) / (2.0 * inputs));
  }
  return d;
}

std::vector<double> make_hann_periodic(int n) {
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) w[i] = 0.5 - 0.5 * std::cos(2.0 * M_PI * i / n);
  return w;
}

PowerSpectrum::PowerSpectrum() : hann_(make_hann_periodic(kWin)) {
  std::lock_guard<std::mutex> lock(planner_mutex());
  in_ = fftw_alloc_real(kFft);
  out_ = fftw_alloc_complex(kBins);
  std::memset(in_, 0, sizeof(double) * kFft);
  plan_ = fftw_plan_dft_r2c_1d(kFft, in_, static_cast<fftw_complex*>(out_), FFTW_ESTIMATE);
}

PowerSpectrum::~PowerSpectrum() {
  std::lock_guard<std::mutex> lock(planner_mutex());
  fftw_destroy_plan(static_cast<fftw_plan>(plan_));
  fftw_free(in_);
  fftw_free(out_);
}

void PowerSpectrum::compute(const float* win, double* power) {
  for (int i = 0; i < kWin; ++i) in_[i] = hann_[i] * win[i];
  // in_[kWin..kFft) stays zero: the window is zero padded to the FFT size.
  fftw_execute(static_cast<fftw_plan>(plan_));
  const fftw_complex* X = static_cast<const fftw_complex*>(out_);
  for (int k = 0; k < kBins; ++k) power[k] = X[k][0] * X[k][0] + X[k][1] * X[k][1];
}

YinPitch::YinPitch() {
  std::lock_guard<std::mutex> lock(planner_mutex());
  constexpr int nc = kPitchFft / 2 + 1;
  a_ = fftw_alloc_real(kPitchFft);
  s_ = fftw_alloc_real(kPitchFft);
  r_ = fftw_alloc_real(kPitchFft);
  fa_ = fftw_alloc_complex(nc);
  fs_ = fftw_alloc_complex(nc);
  std::memset(a_, 0, sizeof(double) * kPitchFft);
  std::memset(s_, 0, sizeof(double) * kPitchFft);
  plan_a_ = fftw_plan_dft_r2c_1d(kPitchFft, a_, static_cast<fftw_complex*>(fa_), FFTW_ESTIMATE);
  plan_s_ = fftw_plan_dft_r2c_1d(kPitchFft, s_, static_cast<fftw_complex*>(fs_), FFTW_ESTIMATE);
  plan_inv_ = fftw_plan_dft_c2r_1d(kPitchFft, static_cast<fftw_complex*>(fa_), r_, FFTW_ESTIMATE);
}

YinPitch::~YinPitch() {
  std::lock_guard<std::mutex> lock(planner_mutex());
  fftw_destroy_plan(static_cast<fftw_plan>(plan_a_));
  fftw_destroy_plan(static_cast<fftw_plan>(plan_s_));
  fftw_destroy_plan(static_cast<fftw_plan>(plan_inv_));
  fftw_free(a_);
  fftw_free(s_);
  fftw_free(r_);
  fftw_free(fa_);
  fftw_free(fs_);
}

PitchResult YinPitch::analyse(const float* seg) {
  constexpr int nc = kPitchFft / 2 + 1;
  prefix_[0] = 0;
  for (int n = 0; n < kPitchSeg; ++n) {
    const double v = seg[n];
    s_[n] = v;
    if (n < kPitchWin) a_[n] = v;
    prefix_[n + 1] = prefix_[n] + v * v;
  }
  fftw_execute(static_cast<fftw_plan>(plan_a_));
  fftw_execute(static_cast<fftw_plan>(plan_s_));
  // conj(A) * S: its inverse is the cross-correlation r(tau) = sum_n a[n] s[n + tau].
  auto* A = static_cast<fftw_complex*>(fa_);
  const auto* S = static_cast<const fftw_complex*>(fs_);
  for (int k = 0; k < nc; ++k) {
    const double re = A[k][0] * S[k][0] + A[k][1] * S[k][1];
    const double im = A[k][0] * S[k][1] - A[k][1] * S[k][0];
    A[k][0] = re;
    A[k][1] = im;
  }
  fftw_execute(static_cast<fftw_plan>(plan_inv_));  // overwrites fa_, which is refilled next frame

  PitchResult out;
  const double e0 = prefix_[kPitchWin];
  const double inv_n = 1.0 / kPitchFft;
  // Cumulative mean normalised difference d'(tau) (YIN, de Cheveigne & Kawahara 2002, step 3).
  cmnd_[0] = 1.0;
  double running = 0;
  for (int tau = 1; tau <= kTauMax; ++tau) {
    const double e_tau = prefix_[tau + kPitchWin] - prefix_[tau];
    const double d = std::max(0.0, e0 + e_tau - 2.0 * r_[tau] * inv_n);
    running += d;
    cmnd_[tau] = running > 0 ? d * tau / running : 1.0;
  }
  // Step 4: the first dip under the threshold, followed down to its local minimum; else the
  // global minimum (then the frame is unvoiced, but its period still sets f0).
  int best = -1;
  for (int tau = kTauMin; tau < kTauMax; ++tau) {
    if (cmnd_[tau] < kYinThreshold) {
      while (tau + 1 < kTauMax && cmnd_[tau + 1] < cmnd_[tau]) ++tau;
      best = tau;
      break;
    }
  }
  const bool dip = best >= 0;
  if (!dip) {
    best = kTauMin;
    for (int tau = kTauMin + 1; tau < kTauMax; ++tau)
      if (cmnd_[tau] < cmnd_[best]) best = tau;
  }
  // Step 5: parabolic interpolation of the period.
  double period = best;
  const double l = cmnd_[best - 1], c = cmnd_[best], r = cmnd_[best + 1];
  const double denom = l - 2.0 * c + r;
  if (denom > 0) period += std::clamp(0.5 * (l - r) / denom, -0.5, 0.5);
  out.f0_hz = 16000.0 / period;
  const bool loud = e0 / kPitchWin >= kSilenceMeanSquare;
  out.voicing = loud ? std::clamp(1.0 - c, 0.0, 1.0) : 0.0;
  out.voiced = loud && dip;
  return out;
}

}  // namespace motus::features_detail
