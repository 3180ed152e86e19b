#include "runtime/stream/lipsync.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "runtime/stream/features.h"

namespace motus {
namespace {

constexpr int kOrder = 18;  // LPC order: 2 + sample rate in kHz
constexpr float kRate = static_cast<float>(kAudioRate);

// Vowel prototypes (F1, F2 in Hz), between adult male and female values of Japanese vowels; /u/
// sits low in F2 as synthesised and as many speakers round it.
struct Proto {
  float f1, f2;
};
constexpr Proto kProtos[5] = {{800, 1300}, {320, 2300}, {330, 1000}, {520, 1950}, {520, 880}};
constexpr float kSpread = 0.16f;  // log-frequency distance at which a vowel's pull halves twice

// Autocorrelation LPC by Levinson-Durbin; false when the window has no energy.
bool lpc(const float* x, int n, double* a) {
  double r[kOrder + 1];
  for (int k = 0; k <= kOrder; ++k) {
    double s = 0;
    for (int i = k; i < n; ++i) s += static_cast<double>(x[i]) * x[i - k];
    r[k] = s;
  }
  if (r[0] <= 1e-12) return false;
  r[0] *= 1.0 + 1e-9;  // a whisper of white noise keeps the recursion stable
  a[0] = 1.0;
  for (int i = 1; i <= kOrder; ++i) a[i] = 0.0;
  double e = r[0];
  double tmp[kOrder + 1];
  for (int i = 1; i <= kOrder; ++i) {
    double acc = r[i];
    for (int j = 1; j < i; ++j) acc += a[j] * r[i - j];
    const double k = -acc / e;
    for (int j = 0; j <= kOrder; ++j) tmp[j] = a[j];
    for (int j = 1; j < i; ++j) a[j] = tmp[j] + k * tmp[i - j];
    a[i] = k;
    e *= 1.0 - k * k;
    if (e <= 0) return false;
  }
  return true;
}

}  // namespace

bool formants(const float* window, int n, float& f1, float& f2) {
  std::vector<float> x(static_cast<size_t>(n));
  // Pre-emphasis (the glottal tilt) and a Hamming window.
  for (int i = 0; i < n; ++i) {
    const float pre = window[i] - (i > 0 ? 0.63f * window[i - 1] : 0.0f);
    x[static_cast<size_t>(i)] = pre * (0.54f - 0.46f * std::cos(6.2831853f * i / (n - 1)));
  }
  double a[kOrder + 1];
  if (!lpc(x.data(), n, a)) return false;
  // Roots of the prediction polynomial: eigenvalues of its companion matrix.
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(kOrder, kOrder);
  for (int j = 0; j < kOrder; ++j) c(0, j) = -a[j + 1];
  for (int i = 1; i < kOrder; ++i) c(i, i - 1) = 1.0;
  const Eigen::VectorXcd roots = Eigen::EigenSolver<Eigen::MatrixXd>(c, false).eigenvalues();
  float found[kOrder];
  int m = 0;
  for (int i = 0; i < roots.size(); ++i) {
    const std::complex<double> z = roots[i];
    if (z.imag() <= 0.01) continue;  // one of each conjugate pair; real roots shape the tilt
    const double f = std::arg(z) * kRate / (2.0 * M_PI);
    const double bw = -std::log(std::abs(z)) * kRate / M_PI;
    if (f > 200.0 && f < 4000.0 && bw < 600.0) found[m++] = static_cast<float>(f);
  }
  if (m < 2) return false;
  std::sort(found, found + m);
  f1 = found[0];
  f2 = found[1];
  return f1 < 1100.0f;
}

void LipSync::push(const float* pcm, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    ring_[pos_] = pcm[i];
    pos_ = (pos_ + 1) % kWindow;
  }
  pushed_ += static_cast<int64_t>(n);
}

Vowels LipSync::update() {
  float w[kWindow];
  for (int i = 0; i < kWindow; ++i) w[i] = ring_[(pos_ + static_cast<size_t>(i)) % kWindow];
  const double step = static_cast<double>(pushed_ - analysed_at_);
  analysed_at_ = pushed_;
  return step > 0 ? this->step(w, step) : out_;
}

Vowels LipSync::step(const float* window, double step_samples) {
  double e = 0;
  for (int i = 0; i < kWindow; ++i) e += static_cast<double>(window[i]) * window[i];
  const float db = 10.0f * std::log10(static_cast<float>(e / kWindow) + 1e-12f);
  const float dt = static_cast<float>(step_samples / kRate);
  // The floor follows the quietest level quickly down and slowly up (1 dB/s); the peak the
  // loudest quickly up and slowly down (2 dB/s), so openness is relative to this speaker here.
  floor_db_ = db < floor_db_ ? db : std::min(floor_db_ + 1.0f * dt, db);
  peak_db_ = db > peak_db_ ? db : peak_db_ - 2.0f * dt;
  peak_db_ = std::max(peak_db_, floor_db_ + 25.0f);
  // Openness grows with the square of the level above the gate (9 dB over the floor), reaching 1
  // at the speaker's recent peak: syllables open the mouth, the dips between them close it.
  const float gate = floor_db_ + 9.0f;
  const float rel = std::clamp((db - gate) / std::max(peak_db_ - gate, 1.0f), 0.0f, 1.0f);
  float open = rel * rel;
  if (db < -65.0f) open = 0.0f;  // digital silence or a muted microphone
  if (open > 0.0f) {
    float f1 = 0, f2 = 0;
    if (formants(window, kWindow, f1, f2)) {
      Vowels p{};
      float sum = 0;
      for (int v = 0; v < 5; ++v) {
        const float d1 = std::log(f1 / kProtos[v].f1), d2 = std::log(f2 / kProtos[v].f2);
        p[v] = std::exp(-(d1 * d1 + d2 * d2) / (2.0f * kSpread * kSpread));
        sum += p[v];
      }
      if (sum > 1e-6f)
        for (int v = 0; v < 5; ++v) shape_[v] = p[v] / sum;
    }
  }
  // Opens fast (25 ms) and closes a little slower (60 ms), as lips do.
  for (int v = 0; v < 5; ++v) {
    const float target = open * shape_[v];
    const float tau = target > out_[v] ? 0.025f : 0.060f;
    out_[v] += (target - out_[v]) * (1.0f - std::exp(-dt / tau));
  }
  // A vowel change opens the new shape faster than the old one closes: keep the total <= 1.
  float sum = 0;
  for (float w : out_) sum += w;
  if (sum > 1.0f)
    for (float& w : out_) w /= sum;
  return out_;
}

void LipTrack::push(const float* pcm, size_t n) {
  buf_.insert(buf_.end(), pcm, pcm + n);
  total_ += static_cast<int64_t>(n);
}

bool LipTrack::get(int64_t f, Vowels& out) {
  const double hop = static_cast<double>(kAudioRate) / kFeatureFps;
  const int half = LipSync::kWindow / 2;
  auto centre = [&](int64_t k) { return static_cast<int64_t>(std::llround(k * hop)); };
  if (f < next_) {  // asked again for the frame just computed
    out = last_;
    return true;
  }
  if (!done_ && centre(f) + half > total_) return false;
  float w[LipSync::kWindow];
  for (; next_ <= f; ++next_) {
    const int64_t start = centre(next_) - half;
    for (int i = 0; i < LipSync::kWindow; ++i) {
      const int64_t s = start + i - buf_first_;
      w[i] = s >= 0 && s < static_cast<int64_t>(buf_.size()) ? buf_[static_cast<size_t>(s)] : 0.0f;
    }
    last_ = ls_.step(w, hop);
  }
  // Keep only what the next frame's window can reach.
  const int64_t keep_from = std::max<int64_t>(0, centre(next_) - half);
  if (keep_from > buf_first_) {
    const size_t drop = static_cast<size_t>(std::min<int64_t>(keep_from - buf_first_, static_cast<int64_t>(buf_.size())));
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(drop));
    buf_first_ += static_cast<int64_t>(drop);
  }
  out = last_;
  return true;
}

std::vector<Vowels> lipsync_track(const float* pcm16k, size_t n, int64_t frames) {
  std::vector<Vowels> out(static_cast<size_t>(std::max<int64_t>(frames, 0)));
  LipTrack t;
  t.push(pcm16k, n);
  t.finish();
  for (int64_t f = 0; f < frames; ++f) t.get(f, out[static_cast<size_t>(f)]);
  return out;
}

}  // namespace motus
