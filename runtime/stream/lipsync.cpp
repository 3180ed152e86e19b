#include "runtime/stream/lipsync.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "runtime/stream/features.h"
#include "runtime/stream/mouth_cues.h"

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

// Articulation thresholds, dB (mouth_cues.h), set on espeak-ng's consonants and checked on real
// speech (docs/face.md, "Lips").
constexpr float kDigitalSilence = -100.0f;  // dBFS
constexpr float kGateBelowPeak = 30.0f;       // the open gate sits at most this far under the peak
constexpr float kConsonantBelowPeak = 40.0f;  // quieter than this is no consonant either
constexpr float kSibilantTilt = 6.0f;         // high bands over the rest: /s z sh/
constexpr float kFricativeTilt = -4.0f;       // a flat spectrum ...
constexpr float kFricativeBelowPeak = 15.0f;  // ... and weak: /f v th/ (a loud one is /i/)
constexpr float kClosedDrop = 6.0f;           // a closure is this much under the last vowel ...
constexpr float kClosedTiltDrop = 12.0f;      // ... with its mid band this much lower against its low
constexpr float kClosedTilt = -12.0f;         // or, alone: mid this far under low (a voice bar)
constexpr float kClosedHigh = -10.0f;         // and little frication
constexpr float kVowelMemoryFade = 25.0f;     // dB/s
constexpr float kNearlyShut = 0.05f;          // openness under which a vowel is ending
constexpr float kStopGap = 0.25f;             // s: silence this soon after a vowel is a stop's gap
// The narrow shapes, as vowel weights every receiver has.
constexpr float kSibilantI = 0.22f, kSibilantE = 0.08f;
constexpr float kSlitI = 0.09f, kSlitU = 0.07f;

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
  // Per-thread scratch, sized on the first call: the live tick finds formants every 10 ms and
  // must not allocate (tests/stream/test_live_alloc.cpp).
  thread_local std::vector<float> x;
  thread_local Eigen::MatrixXd c(kOrder, kOrder);
  thread_local Eigen::EigenSolver<Eigen::MatrixXd> solver(kOrder);
  x.resize(static_cast<size_t>(n));
  // Pre-emphasis (the glottal tilt) and a Hamming window.
  for (int i = 0; i < n; ++i) {
    const float pre = window[i] - (i > 0 ? 0.63f * window[i - 1] : 0.0f);
    x[static_cast<size_t>(i)] = pre * (0.54f - 0.46f * std::cos(6.2831853f * i / (n - 1)));
  }
  double a[kOrder + 1];
  if (!lpc(x.data(), n, a)) return false;
  // Roots of the prediction polynomial: eigenvalues of its companion matrix.
  c.setZero();
  for (int j = 0; j < kOrder; ++j) c(0, j) = -a[j + 1];
  for (int i = 1; i < kOrder; ++i) c(i, i - 1) = 1.0;
  const Eigen::VectorXcd& roots = solver.compute(c, false).eigenvalues();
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

void StepGather::add(const MouthState& s, double distance) {
  const float total = s.vowels[0] + s.vowels[1] + s.vowels[2] + s.vowels[3] + s.vowels[4];
  const bool closure = s.shape == Articulation::kClosed || s.shape == Articulation::kRest;
  if (!any_ || distance < nearest_d_) nearest_ = s, nearest_d_ = distance;
  if (closure && (!closure_ || total < closed_total_)) closed_ = s, closed_total_ = total, closure_ = true;
  loudest_ = any_ ? std::max(loudest_, s.loudness) : s.loudness;
  any_ = true;
}

MouthState StepGather::pick() const {
  MouthState m = closure_ ? closed_ : nearest_;
  m.loudness = m.loudness_ahead = loudest_;
  return m;
}

void LipSync::push(const float* pcm, size_t n) {
  for (size_t i = 0; i < n; ++i) ring_[static_cast<size_t>((pushed_ + static_cast<int64_t>(i)) % kRing)] = pcm[i];
  pushed_ += static_cast<int64_t>(n);
}

Vowels LipSync::update() {
  // A caller that fell far behind resumes at the oldest window the ring still holds.
  const int64_t oldest = ((pushed_ - kRing + kWindow + kHop - 1) / kHop) * kHop;
  if (next_end_ < oldest) next_end_ = oldest;
  StepGather g;
  float w[kWindow];
  for (; next_end_ <= pushed_; next_end_ += kHop) {
    for (int i = 0; i < kWindow; ++i) {
      const int64_t at = next_end_ - kWindow + i;
      w[i] = at >= 0 ? ring_[static_cast<size_t>(at % kRing)] : 0.0f;
    }
    step(w, kHop);
    g.add(state_, static_cast<double>(pushed_ - next_end_));  // the newest is nearest
    last_end_ = next_end_;
  }
  if (!g.empty()) state_ = g.pick();
  return state_.vowels;
}

Vowels two_vowels(const Vowels& v) {
  int a = 0, b = -1;
  for (int i = 1; i < 5; ++i)
    if (v[static_cast<size_t>(i)] > v[static_cast<size_t>(a)]) a = i;
  for (int i = 0; i < 5; ++i)
    if (i != a && (b < 0 || v[static_cast<size_t>(i)] > v[static_cast<size_t>(b)])) b = i;
  Vowels out{};
  const float first = std::clamp(v[static_cast<size_t>(a)], 0.0f, 1.0f);
  out[static_cast<size_t>(a)] = first;
  out[static_cast<size_t>(b)] = std::clamp(std::min(v[static_cast<size_t>(b)], kSecondVowelCap * first), 0.0f, 1.0f - first);
  return out;
}

Vowels LipSync::step(const float* window, double step_samples) {
  const MouthCues cues = mouth_cues(window, kWindow);
  const float db = cues.db;
  const float dt = static_cast<float>(step_samples / kRate);
  // The floor follows the quietest level quickly down and slowly up (1 dB/s); the peak the
  // loudest quickly up and slowly down (2 dB/s), so openness is relative to this speaker here.
  // Digital silence (a muted input, a file's padding) says nothing about the room: it leaves the floor.
  if (db > kDigitalSilence) floor_db_ = db < floor_db_ ? db : std::min(floor_db_ + 1.0f * dt, db);
  peak_db_ = db > peak_db_ ? db : peak_db_ - 2.0f * dt;
  peak_db_ = std::max(peak_db_, floor_db_ + 25.0f);
  // Openness grows with the square of the level above the gate, reaching 1 at the speaker's
  // recent peak. The gate is 9 dB over the floor, or 30 dB under the peak where the floor is
  // lower still (digital silence between words): a stop's gap falls below it and closes the lips.
  const float gate = std::max(floor_db_ + 9.0f, peak_db_ - kGateBelowPeak);
  const float rel = std::clamp((db - gate) / std::max(peak_db_ - gate, 1.0f), 0.0f, 1.0f);
  float open = rel * rel;
  if (db < -65.0f) open = 0.0f;  // digital silence or a muted microphone
  // Consonants are quieter than vowels: they are looked for from a lower gate (6 dB over the
  // floor), so a soft /f/ narrows the mouth instead of resting it.
  const bool audible = db > floor_db_ + 6.0f && db >= -65.0f && db > peak_db_ - kConsonantBelowPeak;
  // Frication only counts beside speech, a vowel heard within about the last second: a steady
  // hiss is no /s/.
  const bool near_vowel = vowel_db_ > floor_db_ + 15.0f;
  Articulation shape = Articulation::kRest;
  if (audible) {
    const float hf = cues.high_over_rest();
    const bool recent_vowel = vowel_db_ > db + kClosedDrop;  // loudest vowel of the last moment, decayed
    if (near_vowel && hf > kSibilantTilt) {
      shape = Articulation::kSibilant;
    } else if (near_vowel && hf > kFricativeTilt && db < peak_db_ - kFricativeBelowPeak) {
      shape = Articulation::kLabiodental;  // flat, weak noise: /f v th/
    } else if (hf < kClosedHigh && ((recent_vowel && cues.mid_over_low() < vowel_mol_ - kClosedTiltDrop) ||
                                    (cues.mid_over_low() < kClosedTilt && db < peak_db_ - 10.0f))) {
      // The voice goes on but its energy has sunk below 400 Hz: a nasal murmur or a voice bar.
      shape = Articulation::kClosed;
    } else {
      shape = open > 0.0f ? Articulation::kVowel : Articulation::kClosed;
    }
  } else if (since_vowel_ < kStopGap) {
    shape = Articulation::kClosed;  // silence just after a vowel, mid-speech: a stop's closed lips
  }
  since_vowel_ = shape == Articulation::kVowel && rel > 0.3f ? 0.0f : since_vowel_ + dt;
  // The loudest vowel of the last moment (it fades by 25 dB/s), the reference a closure drops from.
  vowel_db_ -= kVowelMemoryFade * dt;
  if (shape == Articulation::kVowel && db >= vowel_db_) {
    vowel_db_ = db;
    vowel_mol_ = cues.mid_over_low();
  }
  Vowels target{};
  switch (shape) {
    case Articulation::kVowel: {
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
        // The strongest vowel takes the openness; a second shows beside it, capped.
        const Vowels two = two_vowels(shape_);
        const float lead = std::max(two[0], std::max(two[1], std::max(two[2], std::max(two[3], two[4]))));
        for (int v = 0; v < 5; ++v) target[v] = open * two[v] / std::max(lead, 1e-6f);
        float sum = 0;
        for (float w : target) sum += w;
        if (sum > 1.0f)
          for (float& w : target) w /= sum;
      break;
    }
    case Articulation::kSibilant:  // teeth together, lips apart
      target[1] = kSibilantI;
      target[3] = kSibilantE;
      break;
    case Articulation::kLabiodental:  // the lower lip at the teeth: a slit
      target[1] = kSlitI;
      target[2] = kSlitU;
      break;
    case Articulation::kClosed:
    case Articulation::kRest:
      break;
  }
  // Opens fast (25 ms); closes a little slower (50 ms) from vowel to vowel, as lips do, and
  // rests (or ends a syllable) in 12 ms. A closure is already shut when its sound shows (the lips' seal is what makes
  // the gap or the murmur): it snaps, so a /p/ of 40 ms still reads as closed lips.
  for (int v = 0; v < 5; ++v) {
    // A syllable's end, where the voice falls almost to the gate, closes as quickly as a rest.
    const bool falling_shut = open < kNearlyShut;
    const float tau = target[v] > out_[v]                                  ? 0.025f
                      : shape == Articulation::kClosed                  ? 0.004f
                      : shape == Articulation::kRest || falling_shut   ? 0.012f
                                                                        : 0.050f;
    out_[v] += (target[v] - out_[v]) * (1.0f - std::exp(-dt / tau));
  }
  state_.vowels = two_vowels(out_);
  state_.loudness = state_.loudness_ahead = rel;
  state_.shape = shape;
  return state_.vowels;
}

void LipTrack::push(const float* pcm, size_t n) {
  buf_.insert(buf_.end(), pcm, pcm + n);
  total_ += static_cast<int64_t>(n);
}

bool LipTrack::get(int64_t f, Vowels& out) {
  MouthState m;
  if (!get(f, m)) return false;
  out = m.vowels;
  return true;
}

void LipTrack::advance(int64_t upto) {
  const double hop = static_cast<double>(kAudioRate) / kFeatureFps;
  const int W = LipSync::kWindow;
  float w[LipSync::kWindow];
  while (next_ <= upto) {
    const double centre = next_ * hop;
    const int64_t centre_of_step = step_end_ - W / 2;
    if (centre_of_step > centre + 0.5 * hop) {  // the next step belongs to the next frame
      done_frames_.push_back(gather_.pick());
      gather_.clear();
      ++next_;
      continue;
    }
    if (!done_ && step_end_ > total_) return;  // its window is not complete yet
    for (int i = 0; i < W; ++i) {
      const int64_t s = step_end_ - W + i - buf_first_;
      w[i] = s >= 0 && s < static_cast<int64_t>(buf_.size()) ? buf_[static_cast<size_t>(s)] : 0.0f;
    }
    ls_.step(w, LipSync::kHop);
    gather_.add(ls_.state(), std::abs(static_cast<double>(centre_of_step) - centre));
    step_end_ += LipSync::kHop;
    // Keep only what the next step's window reaches.
    const int64_t keep_from = std::max<int64_t>(0, step_end_ - W);
    if (keep_from > buf_first_) {
      const size_t drop = static_cast<size_t>(std::min<int64_t>(keep_from - buf_first_, static_cast<int64_t>(buf_.size())));
      buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(drop));
      buf_first_ += static_cast<int64_t>(drop);
    }
  }
}

bool LipTrack::get(int64_t f, MouthState& out) {
  const int64_t first = next_ - static_cast<int64_t>(done_frames_.size());
  if (f < first) f = first;  // asked again for a frame already let go: the earliest held
  // The look ahead is part of the answer: it waits for those frames too, so the track never
  // depends on how the speech was chunked (offline, the poses trail the speech by far more).
  advance(f + kAhead);
  if (next_ <= f + kAhead) return false;
  while (next_ - static_cast<int64_t>(done_frames_.size()) < f) done_frames_.pop_front();
  out = done_frames_.front();
  out.loudness_ahead = out.loudness;
  for (size_t k = 0; k <= static_cast<size_t>(kAhead) && k < done_frames_.size(); ++k)
    out.loudness_ahead = std::max(out.loudness_ahead, done_frames_[k].loudness);
  return true;
}

std::vector<MouthState> mouth_track(const float* pcm16k, size_t n, int64_t frames) {
  std::vector<MouthState> out(static_cast<size_t>(std::max<int64_t>(frames, 0)));
  LipTrack t;
  t.push(pcm16k, n);
  t.finish();
  for (int64_t f = 0; f < frames; ++f) t.get(f, out[static_cast<size_t>(f)]);
  return out;
}

}  // namespace motus

namespace motus {

std::vector<Vowels> lipsync_track(const float* pcm16k, size_t n, int64_t frames) {
  std::vector<Vowels> out;
  for (const MouthState& m : mouth_track(pcm16k, n, frames)) out.push_back(m.vowels);
  return out;
}

}  // namespace motus
