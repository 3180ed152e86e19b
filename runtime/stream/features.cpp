// The streaming extractor: keeps only the samples that pending frames still need, and computes
// each frame from exactly the samples around its centre, so chunking never changes a value.
#include "runtime/stream/features.h"

#include "runtime/error.h"
#include "runtime/stream/features_dsp.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace motus {

using namespace features_detail;

namespace {
// Trimming the consumed head of the buffer only once it is this long keeps push() amortised O(n).
constexpr size_t kTrimThreshold = 1 << 14;
}  // namespace

struct FeatureExtractor::Impl {
  MelBank mel = make_mel_bank(kMelBands, kFft, kAudioRate, 0.0, kAudioRate / 2.0);
  std::vector<double> dct = make_dct_ortho(kMfccCount, kMelBands);
  PowerSpectrum spectrum;
  YinPitch yin;

  std::vector<float> buf;   // samples from index buf_start on (negative indices are the zero pre-roll)
  int64_t buf_start = 0;
  int64_t pushed = 0;
  int64_t next_frame = 0;
  int64_t end_frames = -1;  // frame_count(pushed) once finished
  bool have_prev = false;
  bool prev_voiced = false;
  double prev_pitch = 0;
  std::array<double, kMelBands> prev_logmel{};
  std::array<double, kBins> power{};
  std::vector<float> ready;  // frames computed, not yet popped

  Impl() { clear(); }

  void clear() {
    buf.assign(kLookback, 0.0f);  // the signal is zero before sample 0
    buf_start = -kLookback;
    pushed = 0;
    next_frame = 0;
    end_frames = -1;
    have_prev = prev_voiced = false;
    prev_pitch = 0;
    ready.clear();
  }

  void compute_frame(int64_t c, float* out) {
    const float* seg = buf.data() + (c - kPitchBack - buf_start);
    const float* win = seg + kPitchBack - kWin / 2;

    spectrum.compute(win, power.data());
    std::array<double, kMelBands> logmel;
    for (int m = 0; m < kMelBands; ++m) {
      const auto& w = mel.weights[m];
      const double* p = power.data() + mel.first[m];
      double acc = 0;
      for (size_t k = 0; k < w.size(); ++k) acc += w[k] * p[k];
      logmel[m] = 10.0 * std::log10(std::max(acc, 1e-10));
      out[kMelOffset + m] = static_cast<float>(logmel[m]);
    }
    for (int j = 0; j < kMfccCount; ++j) {
      const double* d = dct.data() + j * kMelBands;
      double acc = 0;
      for (int m = 0; m < kMelBands; ++m) acc += d[m] * logmel[m];
      out[kMfccOffset + j] = static_cast<float>(acc);
    }

    double energy = 0;
    for (int i = 0; i < kWin; ++i) energy += static_cast<double>(win[i]) * win[i];
    out[kLogEnergyIndex] = static_cast<float>(std::log(energy / kWin + 1e-10));

    const PitchResult p = yin.analyse(seg);
    const double pitch = p.voiced ? std::log(p.f0_hz) : 0.0;
    out[kPitchIndex] = static_cast<float>(pitch);
    out[kPitchDeltaIndex] = static_cast<float>(p.voiced && prev_voiced ? pitch - prev_pitch : 0.0);
    out[kVoicingIndex] = static_cast<float>(p.voicing);

    double flux = 0;
    if (have_prev)
      for (int m = 0; m < kMelBands; ++m) flux += std::max(0.0, logmel[m] - prev_logmel[m]);
    out[kOnsetIndex] = static_cast<float>(flux / kMelBands);

    prev_logmel = logmel;
    prev_voiced = p.voiced;
    prev_pitch = pitch;
    have_prev = true;
  }

  // Emits every frame whose samples are all present.
  void drain() {
    for (;;) {
      if (end_frames >= 0 && next_frame >= end_frames) break;
      const int64_t c = frame_center(next_frame);
      if (c + kLookahead > buf_start + static_cast<int64_t>(buf.size())) break;
      const size_t at = ready.size();
      ready.resize(at + kFeatureDim);
      compute_frame(c, ready.data() + at);
      ++next_frame;
    }
    const int64_t keep_from = frame_center(next_frame) - kLookback;
    const int64_t drop = keep_from - buf_start;
    if (drop > 0 && static_cast<size_t>(drop) >= kTrimThreshold) {
      buf.erase(buf.begin(), buf.begin() + drop);
      buf_start = keep_from;
    }
  }
};

FeatureExtractor::FeatureExtractor() : impl_(std::make_unique<Impl>()) {}
FeatureExtractor::~FeatureExtractor() = default;
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept = default;

void FeatureExtractor::push(const float* samples, size_t n) {
  Impl& s = *impl_;
  if (s.end_frames >= 0) throw RuntimeError("FeatureExtractor::push after finish()");
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(samples[i]))
      throw InputError("audio", std::string("sample ") + std::to_string(s.pushed + static_cast<int64_t>(i)) +
                                    " is " + (std::isnan(samples[i]) ? "NaN" : "infinite"));
  s.buf.insert(s.buf.end(), samples, samples + n);
  s.pushed += static_cast<int64_t>(n);
  s.drain();
}

size_t FeatureExtractor::pop(std::vector<float>& frames) {
  Impl& s = *impl_;
  const size_t k = s.ready.size() / kFeatureDim;
  frames.insert(frames.end(), s.ready.begin(), s.ready.end());
  s.ready.clear();
  return k;
}

void FeatureExtractor::finish() {
  Impl& s = *impl_;
  if (s.end_frames >= 0) return;
  s.end_frames = frame_count(s.pushed);
  // The signal is zero past its end: pad what the last frames need.
  if (s.end_frames > 0) {
    const int64_t need_end = frame_center(s.end_frames - 1) + kLookahead;
    const int64_t have_end = s.buf_start + static_cast<int64_t>(s.buf.size());
    if (need_end > have_end) s.buf.resize(s.buf.size() + static_cast<size_t>(need_end - have_end), 0.0f);
  }
  s.drain();
}

void FeatureExtractor::reset() { impl_->clear(); }

int FeatureExtractor::lookahead_samples() { return kLookahead; }
int64_t FeatureExtractor::samples_pushed() const { return impl_->pushed; }
int64_t FeatureExtractor::frames_emitted() const { return impl_->next_frame; }

std::vector<float> extract_features(const float* audio16k, size_t n) {
  FeatureExtractor fx;
  fx.push(audio16k, n);
  fx.finish();
  std::vector<float> out;
  out.reserve(static_cast<size_t>(frame_count(static_cast<int64_t>(n))) * kFeatureDim);
  fx.pop(out);
  return out;
}

std::vector<float> extract_features_chunked(const float* audio16k, size_t n, size_t chunk) {
  if (chunk == 0) chunk = 1;
  FeatureExtractor fx;
  std::vector<float> out;
  for (size_t i = 0; i < n; i += chunk) {
    fx.push(audio16k + i, std::min(chunk, n - i));
    fx.pop(out);
  }
  fx.finish();
  fx.pop(out);
  return out;
}

}  // namespace motus
