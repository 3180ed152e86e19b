// The streaming runtime as one object: speech in, timestamped poses out. The CLI (`motus
// render`, `motus live`) and the C plugin drive it the same way:
//
//   Pipeline p(options);                 // loads the model, plans buffers
//   p.add_sink(&bvh_writer);             // optional callbacks, called on the scheduler thread
//   p.start();                           // live: starts the 30 Hz motion tick thread
//   p.feed_audio(samples, n, 16000, t);  // any thread, any chunk size; never waits on the model
//   p.poll_pose(pose);                   // any thread; non-blocking
//   p.set_style(emotion, identity);      // takes effect at the next window, cross-faded
//   p.finish();                          // end of speech: offline flushes, live drains and stops
//
// Offline (PipelineMode::kOffline): 300-frame windows, stride 270, 30-frame linear cross-fade,
// windows generated in batches; the poses depend only on the audio samples, the style and the
// seed, never on how the audio was chunked or on timing. feed_audio() does the work on the
// caller's thread. Memory is bounded (one batch of windows) for any length.
//
// Live (PipelineMode::kLive): short windows, each continuing the previous output through the
// model's inpainting mask, generated on a model thread; a motion tick publishes one pose every
// 1/30 s at a fixed playout delay behind capture. A window that misses its deadline does not
// stop the motion: the pose eases toward an idle pose and blends back when the window arrives.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "runtime/model/generator.h"
#include "runtime/stream/latency_stats.h"
#include "runtime/stream/pose_stream.h"
#include "runtime/stream/root_policy.h"
#include "runtime/stream/window_plan.h"

namespace motus {

class Model;
class WindowModel;

enum class PipelineMode { kOffline, kLive };

// The live window plan (runtime/stream/window_plan.h holds its one set of defaults) and the
// playout delay.
struct LiveWindowing : LivePlan {
  // How far the published motion trails capture, seconds. <= 0 = derived from the window plan
  // and the measured model time at start-up.
  double playout_delay = 0.0;
};

struct PipelineOptions {
  PipelineMode mode = PipelineMode::kOffline;
  std::string model_path = "assets/models/default.safetensors";
  int threads = 0;  // model thread pool size; 0 = every hardware thread
  // steps <= 0 / guidance < 0 (the defaults): the model file's for this mode.
  SamplerSettings sampler;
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
  double root_time_constant = 3.0;  // seconds: drift slower than this is removed when pinned
  // Low-pass cutoff for the published motion, Hz (runtime/stream/pose_smoother.h), applied to every
  // consumer with its lag compensated: offline after the root policy, live on the model's track
  // ahead of publication (the window's lookahead frames; PipelineStats::smooth_lag is what is
  // left). < 0 = the model's default (its smooth_hz; none for a WindowModel without a file), 0 = off.
  double smooth_hz = -1.0;
  // Poses held for poll_pose(); the oldest is dropped (and counted) when nobody polls.
  size_t pose_queue = 256;
  // Offline: what a non-finite sample does. false (the CLI: a file with NaN in it is a bad
  // file) throws InputError naming the sample; true (the C library) makes it silence and counts
  // it in PipelineStats::audio_nonfinite, as live mode always does.
  bool guard_audio = false;
};

// Sampler steps for a model without a file (a test's WindowModel); a model file carries its own
// (ModelConfig::offline_steps / live_steps, which default to these for files from before).
constexpr int kDefaultOfflineSteps = 25;
constexpr int kDefaultLiveSteps = 6;
inline int default_steps(PipelineMode mode) { return mode == PipelineMode::kLive ? kDefaultLiveSteps : kDefaultOfflineSteps; }

struct PipelineStats {
  LatencySummary latency;      // capture of a moment's speech -> publication of its pose
  // Live: capture of the speech the mouth shows -> publication (lip sync's own short path, which
  // does not wait for the body's playout delay), over the poses published while speech arrived.
  LatencySummary mouth_latency;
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
  double smooth_hz = 0;        // the output low-pass in use, Hz (0 = off)
  int sampler_steps = 0;       // the sampler steps in use (the model's default when none was given)
  float guidance = 0;          // the guidance weight in use
  double smooth_lag = 0;       // how far it makes the motion trail the speech, seconds: what the
                               // lag compensation leaves (offline and live run the filter ahead;
                               // -14 ms at 4 Hz, a slight lead)
};

class Pipeline {
 public:
  explicit Pipeline(const PipelineOptions& options);
  // Shares an already loaded model (several streams, tests).
  Pipeline(std::shared_ptr<const Model> model, const PipelineOptions& options);
  // Any WindowModel (runtime/stream/scheduler_model.h), e.g. the real engine wrapped by a test.
  Pipeline(std::unique_ptr<WindowModel> model, const PipelineOptions& options);
  ~Pipeline();  // stops the threads
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Live: starts the motion tick and model threads. Offline: no-op. Called by the first
  // feed_audio() when not called before.
  void start();

  // Mono samples at `sample_rate` (resampled to 16 kHz when different). `capture_time` is the
  // motus-clock time of samples[0]; < 0 = "now minus the chunk's duration" (a host that just
  // received the chunk). Live: copies into a lock-free ring and returns (drops and counts
  // when full); safe to call from a real-time thread at 16 kHz. Offline: generates every
  // window the new audio completes, on the caller's thread.
  // Returns false when some of the samples were dropped (live: the ring was full, because audio
  // came faster than real time or the tick thread stalled); they are counted in
  // PipelineStats::audio_dropped either way.
  bool feed_audio(const float* samples, size_t n, int sample_rate = 16000, double capture_time = -1.0);

  // End of speech. Offline: generates the remaining windows and publishes every pose. Live:
  // publishes the motion up to the end of the speech, then stops the threads.
  void finish();

  // Non-blocking: the next published pose, false when none is waiting.
  bool poll_pose(TimedPose& out);
  // Waits up to timeout_s for a pose; false on timeout or after the end of the stream.
  bool wait_pose(TimedPose& out, double timeout_s);

  // Consumers called on the scheduler thread, in frame order (add before start/feed).
  void add_sink(PoseSink* sink);

  // Emotion / identity for the next window (indices into the model's tables; throws
  // InputError when out of range). The change is cross-faded like any window seam.
  void set_style(int emotion, int identity);
  // Classifier-free guidance weight for the next window on (live; 0..kMaxGuidance, finite;
  // throws InputError otherwise, or in offline mode where the windows are batched ahead).
  static constexpr float kMaxGuidance = 20.0f;
  void set_guidance(float guidance);
  // The weight in use (the last set_guidance, else the sampler setting).
  float guidance() const;
  // Output low-pass cutoff from the next published pose on (live; 0 = off, else < 15 Hz; throws
  // InputError otherwise, or in offline mode). The new filter starts at rest on that pose.
  void set_smoothing(double cutoff_hz);
  // The cutoff in use, Hz (0 = off).
  double smoothing() const;
  // Names -> indices through the model's tables ("neutral", "2_scott", or a number).
  int emotion_index(const std::string& name_or_index) const;
  int identity_index(const std::string& name_or_index) const;

  PipelineStats stats() const;
  // Live: why the stream stopped early ("" while it runs or after a normal end). A sink or the
  // tick thread that throws ends the stream instead of the process; this says what happened.
  std::string error() const;
  // The loaded model (nullptr when built on a caller's WindowModel).
  const Model* model() const;
  const PipelineOptions& options() const;
  // The pose the motion rests in when there is no speech (arms down, from the model's stats).
  const Pose& idle_pose() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace motus
