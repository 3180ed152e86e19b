// Shared tail of every source: native-rate mono -> 16 kHz -> fixed-size chunks with sample
// positions. Internal to runtime/stream.
#pragma once
#include "runtime/stream/audio_source.h"
#include "runtime/stream/resample.h"

#include <string>
#include <vector>

namespace motus::audio_detail {

class Chunker {
 public:
  Chunker(double in_rate, size_t chunk_samples);
  // Adds native-rate mono samples; `end` flushes the resampler.
  void add(const float* mono, size_t n, bool end);
  size_t pending() const { return pending_.size() - head_; }
  // Moves up to chunk_samples into `out` (all that is left when `final`). False if nothing to give.
  bool take(AudioChunk& out, bool final, double capture_origin);
  size_t chunk_samples() const { return chunk_; }

 private:
  Resampler rs_;
  size_t chunk_;
  std::vector<float> pending_;
  size_t head_ = 0;
  int64_t produced_ = 0;
};

// Downmix interleaved frames to mono by the mean of channels, rejecting NaN/Inf with a message
// that gives the time in the source. `first_frame` is the index of frames[0] in the stream.
void downmix_checked(const float* interleaved, size_t frames, int channels, double rate, int64_t first_frame,
                     const std::string& source, std::vector<float>& mono);

}  // namespace motus::audio_detail
