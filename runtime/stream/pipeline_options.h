// What a Pipeline is built with (PipelineOptions) and what it reports (PipelineStats), for both
// modes. The CLI, the C library and the Python binding fill these; "the model's default" values
// are resolved once, when the Pipeline is built (pipeline.cpp).
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "runtime/model/generator.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/stream/latency_stats.h"
#include "runtime/stream/root_policy.h"
#include "runtime/stream/window_plan.h"

namespace motus {

enum class PipelineMode { kOffline, kLive };

// The live window plan (runtime/stream/window_plan.h holds its one set of defaults) and the
// playout delay.
struct LiveWindowing : LivePlan {
  // How far the published motion trails capture, seconds. <= 0 = derived from the window plan
  // and the measured model time at start-up.
  double playout_delay = 0.0;
};

inline constexpr int kLiveDefaultThreads = 1;  // PipelineOptions::threads says why

struct PipelineOptions {
  PipelineMode mode = PipelineMode::kOffline;
  std::string model_path = "assets/models/default.safetensors";
  // Model thread pool size; 0 = the mode's default: every hardware thread offline, one live. A
  // live window (32 frames) is too small to split: on 2 cores, 2 threads take the same 10 ms per
  // window as one when idle, but in a stream each op then waits for whichever thread the tick,
  // audio or render thread displaced, and windows took p95 50 ms against one thread's 20.
  int threads = 0;
  // Unset steps / guidance: the model file's for this mode (resolve_sampler, once, when the
  // Pipeline is built; PipelineStats says what was used).
  SamplerRequest sampler;
  // Retrieval-augmented sampling's capture (#32; runtime/retrieval/exemplar_retriever.h:
  // make_exemplars), shared by every window of the stream, offline and live alike. Null with
  // retrieval resolved to anything but off is an InputError naming "library".
  std::shared_ptr<const ExemplarSource> exemplars;
  int emotion = 0, identity = 0;  // indices into the model's tables
  uint64_t seed = 0;

  // Offline windowing (MMoFusion's long-sequence sampling: 300-frame windows, stride 270,
  // 30-frame cross-fades; window_plan.h).
  OfflinePlan offline;
  int offline_batch = 4;  // windows denoised together per generate() call

  LiveWindowing live;
  // Root heading / XZ position of the published poses (runtime/stream/root_policy.h): pinned
  // keeps the avatar in place facing the camera (sway kept, drift removed); free is the
  // model's own trajectory. Applied to every consumer (sinks and poll_pose alike).
  RootPolicy root = RootPolicy::kPinned;
  // Seconds: drift slower than this is removed when pinned (root_policy.h says why 2 s).
  double root_time_constant = kPinnedRootSeconds;
  // Low-pass cutoff for the published motion, Hz (runtime/stream/pose_smoother.h), applied to every
  // consumer with its lag compensated: offline after the root policy, live on the model's track
  // ahead of publication (the window's lookahead frames; PipelineStats::smooth_lag is what is
  // left). < 0 = the model's default (its smooth_hz, live its live_smooth_hz; none for a
  // WindowModel without a file), 0 = off.
  double smooth_hz = -1.0;
  // Poses held for poll_pose(); the oldest is dropped (and counted) when nobody polls.
  size_t pose_queue = 256;
  // Offline: what a non-finite sample does. false (the CLI: a file with NaN in it is a bad
  // file) throws InputError naming the sample; true (the C library) makes it silence and counts
  // it in PipelineStats::audio_nonfinite, as live mode always does.
  bool guard_audio = false;
};

struct PipelineStats {
  LatencySummary latency;      // capture of a moment's speech -> publication of its pose
  // Live: capture of the speech the mouth shows -> publication (lip sync's own short path, which
  // does not wait for the body's playout delay), over the poses published while speech arrived.
  LatencySummary mouth_latency;
  // Live with --vmc: the same speech captured -> the frame carrying its Blend/Apply sent (zero
  // count when there is no VMC sink; filled in by the caller that owns the sink).
  LatencySummary mouth_sent_latency;
  int64_t deadline_misses = 0; // live: windows that were not ready when their first frame was due
  int64_t windows = 0;         // windows generated
  int64_t frames = 0;          // poses published
  int64_t hold_frames = 0;     // poses published from the miss path (hold / blend-in)
  int64_t audio_dropped = 0;   // samples lost because the input ring was full
  int64_t audio_nonfinite = 0; // NaN / Inf samples turned into silence (live, or guard_audio)
  int64_t audio_clipped = 0;   // samples beyond +-kMaxSampleMagnitude, clamped
  int64_t input_capacity = 0;  // live: samples (16 kHz) the input ring holds
  int64_t poses_dropped = 0;   // poses dropped from the poll queue (nobody polled)
  double model_seconds = 0;    // wall time inside the generator
  double playout_delay = 0;    // live: the delay in use, seconds
  double playout_initial = 0;  // live: where it started (the warm-up's floor, or --playout-delay)
  double playout_max = 0;      // live: the most it grew to (playout_delay.h)
  double window_slack_min = 0; // live: least time a window landed before its first frame was due
  LatencySummary window_ms;    // live: the model's time per window
  double window_budget = 0;    // live: seconds between windows (the plan's hop); a model slower than it cannot keep up
  double warmup_window = 0;    // live: the model's time per window measured at start (0: fixed delay, no warm-up)
  double smooth_hz = 0;        // the output low-pass in use, Hz (0 = off)
  int sampler_steps = 0;       // the sampler steps in use (the model's default when none was given)
  float guidance = 0;          // the guidance weight in use
  std::string retrieval = "off";  // retrieval-augmented sampling in use (#32) and its strength
  float retrieval_strength = 0;
  int64_t retrieval_windows = 0;  // windows that got an exemplar
  double retrieval_cpu_ms_per_window = 0;  // thread CPU time of their retrieval (live budget: 2 ms)
  double smooth_lag = 0;       // how far it makes the motion trail the speech, seconds: what the
                               // lag compensation leaves (offline and live run the filter ahead;
                               // -14 ms at 4 Hz, a slight lead)
};

}  // namespace motus
