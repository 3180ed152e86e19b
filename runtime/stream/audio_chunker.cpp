#include "runtime/stream/audio_chunker.h"

#include "runtime/error.h"
#include "runtime/stream/features.h"

#include <cmath>
#include <cstdio>

namespace motus::audio_detail {

Chunker::Chunker(double in_rate, size_t chunk_samples)
    : rs_(in_rate, kAudioRate), chunk_(chunk_samples == 0 ? kDefaultChunkSamples : chunk_samples) {}

void Chunker::add(const float* mono, size_t n, bool end) {
  // Compact the consumed head before it grows past a chunk's worth of reuse.
  if (head_ > 0 && head_ >= pending_.size() / 2) {
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(head_));
    head_ = 0;
  }
  rs_.process(mono, n, pending_, end);
}

bool Chunker::take(AudioChunk& out, bool final, double capture_origin) {
  const size_t avail = pending();
  if (avail == 0 || (!final && avail < chunk_)) return false;
  const size_t k = std::min(avail, chunk_);
  out.samples.assign(pending_.begin() + static_cast<std::ptrdiff_t>(head_),
                     pending_.begin() + static_cast<std::ptrdiff_t>(head_ + k));
  out.first_sample = produced_;
  out.capture_time = capture_origin + static_cast<double>(produced_) / kAudioRate;
  produced_ += static_cast<int64_t>(k);
  head_ += k;
  return true;
}

void downmix_checked(const float* x, size_t frames, int channels, double rate, int64_t first_frame,
                     const std::string& source, std::vector<float>& mono) {
  mono.resize(frames);
  for (size_t f = 0; f < frames; ++f) {
    const float* p = x + f * static_cast<size_t>(channels);
    double acc = 0;
    for (int c = 0; c < channels; ++c) {
      if (!std::isfinite(p[c])) {
        char where[96];
        std::snprintf(where, sizeof where, "sample %lld (%.3f s), channel %d is %s",
                      static_cast<long long>(first_frame + static_cast<int64_t>(f)),
                      (first_frame + static_cast<double>(f)) / rate, c, std::isnan(p[c]) ? "NaN" : "infinite");
        throw InputError(source, where);
      }
      acc += p[c];
    }
    mono[f] = static_cast<float>(acc / channels);
  }
}

}  // namespace motus::audio_detail
