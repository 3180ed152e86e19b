#include "runtime/stream/resample.h"

#include "runtime/error.h"
#include "runtime/stream/features.h"

#include <samplerate.h>

#include <string>

namespace motus {

// SRC_SINC_MEDIUM_QUALITY: 97 dB SNR and 90% of the band kept, several times faster than
// BEST; features only use content below 8 kHz, which it keeps intact.
Resampler::Resampler(double in_rate, double out_rate) : ratio_(out_rate / in_rate) {
  if (in_rate == out_rate) return;
  int err = 0;
  state_ = src_new(SRC_SINC_MEDIUM_QUALITY, 1, &err);
  if (!state_) throw RuntimeError(std::string("libsamplerate: ") + src_strerror(err));
}

Resampler::~Resampler() {
  if (state_) src_delete(static_cast<SRC_STATE*>(state_));
}

void Resampler::process(const float* in, size_t n, std::vector<float>& out, bool end) {
  if (!state_) {
    out.insert(out.end(), in, in + n);
    return;
  }
  tmp_.resize(static_cast<size_t>(n * ratio_) + 64);
  SRC_DATA d{};
  d.src_ratio = ratio_;
  d.end_of_input = end ? 1 : 0;
  // Loop: with end_of_input the tail can take several calls; otherwise one call consumes all.
  for (;;) {
    d.data_in = in;
    d.input_frames = static_cast<long>(n);
    d.data_out = tmp_.data();
    d.output_frames = static_cast<long>(tmp_.size());
    const int err = src_process(static_cast<SRC_STATE*>(state_), &d);
    if (err) throw RuntimeError(std::string("libsamplerate: ") + src_strerror(err));
    out.insert(out.end(), tmp_.begin(), tmp_.begin() + d.output_frames_gen);
    in += d.input_frames_used;
    n -= static_cast<size_t>(d.input_frames_used);
    if (n == 0 && (!end || d.output_frames_gen == 0)) break;
  }
}

bool RateFollower::set_rate(int rate, std::vector<float>& tail) {
  if (rate == rate_) return false;
  const bool had = filter_ != nullptr;
  if (had) flush(tail);
  rate_ = rate;
  if (rate != kAudioRate) filter_ = std::make_unique<Resampler>(rate, kAudioRate);
  return had;
}

void RateFollower::process(const float* in, size_t n, std::vector<float>& out) {
  out.clear();
  if (filter_) filter_->process(in, n, out, false);
  else out.insert(out.end(), in, in + n);
}

void RateFollower::flush(std::vector<float>& out) {
  out.clear();
  if (!filter_) return;
  const float none = 0.0f;
  filter_->process(&none, 0, out, true);
  filter_.reset();
  rate_ = 0;
}

}  // namespace motus
