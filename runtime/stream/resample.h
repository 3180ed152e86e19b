// Streaming sample-rate conversion to 16 kHz (libsamplerate). Same-rate input passes through
// untouched, so 16 kHz files reach the features bit-exact.
#pragma once
#include <cstddef>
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

}  // namespace motus
