#include "apps/motus/stats_json.h"

#include <fstream>

#include <nlohmann/json.hpp>

#include "runtime/error.h"
#include "runtime/stream/features.h"

namespace motus::cli {

std::string stats_json(const PipelineStats& s) {
  nlohmann::ordered_json j;
  j["latency_ms"] = {{"p50", s.latency.p50_ms}, {"p95", s.latency.p95_ms}, {"max", s.latency.max_ms}};
  j["mouth_latency_ms"] = {{"p50", s.mouth_latency.p50_ms}, {"p95", s.mouth_latency.p95_ms}, {"max", s.mouth_latency.max_ms}};
  if (s.mouth_sent_latency.samples > 0)
    j["mouth_sent_latency_ms"] = {{"p50", s.mouth_sent_latency.p50_ms}, {"p95", s.mouth_sent_latency.p95_ms},
                                  {"max", s.mouth_sent_latency.max_ms}};
  j["deadline_misses"] = s.deadline_misses;
  j["windows"] = s.windows;
  j["frames"] = s.frames;
  if (s.playout_initial > 0) {
    // Live: the body's delay behind capture (it starts at the warm-up's floor and grows when
    // windows land late), the model's time per window and the closest a window came to its deadline.
    j["playout_ms"] = {{"initial", s.playout_initial * 1e3}, {"max", s.playout_max * 1e3}, {"final", s.playout_delay * 1e3}};
    j["window_ms"] = {{"p50", s.window_ms.p50_ms}, {"p95", s.window_ms.p95_ms}, {"max", s.window_ms.max_ms}};
    j["window_slack_min_ms"] = s.window_slack_min * 1e3;
    // The time a window has before the next is due, and what the warm-up measured (0: a fixed
    // --playout-delay skipped it): window_ms above this budget means every window misses.
    j["window_budget_ms"] = s.window_budget * 1e3;
    j["warmup_window_ms"] = s.warmup_window * 1e3;
  }
  // The output low-pass: the latency above is to publication; the smoothed motion trails its
  // speech by lag_ms more.
  j["smoothing"] = {{"cutoff_hz", s.smooth_hz}, {"lag_ms", s.smooth_lag * 1e3}};
  // Input that did not reach the model as given: dropped (ring full), non-finite (made
  // silence), clipped (beyond +-kMaxSampleMagnitude). All zero on a healthy run.
  j["audio"] = {{"dropped", s.audio_dropped}, {"nonfinite", s.audio_nonfinite}, {"clipped", s.audio_clipped},
                {"capacity_seconds", static_cast<double>(s.input_capacity) / kAudioRate}};
  return j.dump(2) + "\n";
}

void write_stats_json(const PipelineStats& stats, const std::string& path) {
  std::ofstream f(path);
  if (!f) throw InputError(path, "cannot open for writing");
  f << stats_json(stats);
  if (!f) throw InputError(path, "write failed");
}

}  // namespace motus::cli
