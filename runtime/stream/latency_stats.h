// Latency percentiles over a stream of any length in constant memory: a histogram of 0.25 ms
// bins up to 30 s (larger values land in the last bin; the max is kept exactly).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace motus {

struct LatencySummary {
  double p50_ms = 0, p95_ms = 0, max_ms = 0;
  int64_t samples = 0;
};

class LatencyStats {
 public:
  LatencyStats();
  void add(double seconds);
  int64_t count() const { return count_; }
  // q in [0, 1]; milliseconds; 0 when empty.
  double percentile_ms(double q) const;
  double max_ms() const { return max_ms_; }
  void reset();
  LatencySummary summary() const { return {percentile_ms(0.5), percentile_ms(0.95), max_ms_, count_}; }

 private:
  static constexpr double kBinMs = 0.25;
  std::vector<uint32_t> bins_;
  int64_t count_ = 0;
  double max_ms_ = 0;
};

}  // namespace motus
