#include "runtime/stream/latency_stats.h"

#include <algorithm>
#include <cmath>

namespace motus {

LatencyStats::LatencyStats() : bins_(static_cast<size_t>(30000.0 / kBinMs) + 1, 0) {}

void LatencyStats::add(double seconds) {
  const double ms = std::max(0.0, seconds * 1000.0);
  const size_t bin = std::min(bins_.size() - 1, static_cast<size_t>(ms / kBinMs));
  ++bins_[bin];
  ++count_;
  max_ms_ = std::max(max_ms_, ms);
}

double LatencyStats::percentile_ms(double q) const {
  if (count_ == 0) return 0.0;
  // Nearest rank, reported at the bin's upper edge (a conservative figure), capped by the max.
  const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(q * static_cast<double>(count_))));
  int64_t seen = 0;
  for (size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= rank) return std::min(max_ms_, (static_cast<double>(i) + 1.0) * kBinMs);
  }
  return max_ms_;
}

void LatencyStats::reset() {
  std::fill(bins_.begin(), bins_.end(), 0u);
  count_ = 0;
  max_ms_ = 0;
}

}  // namespace motus
