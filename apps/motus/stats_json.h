// `motus live --stats-json F`: the run's PipelineStats as a JSON document. The CLI's format, not
// the runtime's: a C host reads motus_stats, a Python one the binding's dict.
#pragma once
#include <string>

#include "runtime/stream/pipeline_options.h"

namespace motus::cli {

// {"latency_ms": {"p50", "p95", "max"}, "mouth_latency_ms": {the same, for the lip sync's path},
// "mouth_sent_latency_ms": {the same, to the VMC frame sent; only with a VMC sink},
// "deadline_misses", "windows", "frames", live only: "playout_ms", "window_ms",
// "window_slack_min_ms", "window_budget_ms", "warmup_window_ms"; "smoothing": {"cutoff_hz",
// "lag_ms"}, "audio": {"dropped", "nonfinite", "clipped", "capacity_seconds"}}.
std::string stats_json(const PipelineStats& stats);
// Writes stats_json() to `path`; throws InputError when the file cannot be written.
void write_stats_json(const PipelineStats& stats, const std::string& path);

}  // namespace motus::cli
