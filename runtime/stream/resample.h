// Streaming sample-rate conversion to 16 kHz (libsamplerate). Same-rate input passes through
// untouched, so 16 kHz files reach the features bit-exact.
#pragma once
#include <cstddef>
#include <memory>
#include <vector>

namespace motus {

class Resampler {
 public:
  Resampler(double in_rate, double out_rate);
  ~Resampler();
  Resampler(const Resampler&) = delete;
  Resampler& operator=(const Resampler&) = delete;

  // Converts n mono samples, appending the output to `out`. `end` flushes the filter tail.
  void process(const float* in, size_t n, std::vector<float>& out, bool end);
  bool passthrough() const { return state_ == nullptr; }

  // Rates libsamplerate can convert to 16 kHz (its ratio limit is 256).
  static constexpr double kMinRate = 1000, kMaxRate = 768000;

 private:
  void* state_ = nullptr;  // SRC_STATE*
  double ratio_ = 1;
  std::vector<float> tmp_;
};

// Speech whose rate may change between chunks, to 16 kHz: the one owner of the bookkeeping live
// capture and offline feeding share. A new rate starts a new filter after the old one's tail
// (speech from before the change) is handed back; 16 kHz needs no filter at all.
class RateFollower {
 public:
  // Before converting samples at `rate`. True when a filter at another rate was running: its
  // tail is then in `tail` (cleared first), to be used before this rate's samples.
  bool set_rate(int rate, std::vector<float>& tail);
  // n samples at the last set_rate's rate, converted into `out` (cleared first).
  void process(const float* in, size_t n, std::vector<float>& out);
  // The running filter's tail into `out` (cleared first; empty without a filter); the filter
  // ends, so a later chunk starts afresh.
  void flush(std::vector<float>& out);
  bool filtering() const { return filter_ != nullptr; }

 private:
  std::unique_ptr<Resampler> filter_;
  int rate_ = 0;
};

}  // namespace motus
