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
// 1/30 s at a playout delay behind capture (measured at start, raised when windows land late:
// playout_delay.h). A window that misses its deadline does not
// stop the motion: the pose eases toward an idle pose and blends back when the window arrives.
//
// Each mode is its own pipeline (pipeline_offline.h, pipeline_live.h) and both publish through
// one PosePublisher (pose_publisher.h: root policy -> smoother -> face -> sinks -> poll queue);
// this class resolves the defaults, checks what callers pass, and forwards.
#pragma once
#include "runtime/model/sampler_limits.h"
#include <memory>
#include <string>

#include "runtime/stream/pipeline_options.h"
#include "runtime/stream/pose_stream.h"

namespace motus {

class Model;
class WindowModel;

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
  static constexpr float kMaxGuidance = motus::kMaxGuidance;  // sampler_limits.h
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
  // Whether error() is set, and the samples dropped so far (PipelineStats::audio_dropped):
  // atomic reads only, so a real-time feeding thread can check them on every call.
  bool failed() const;
  uint64_t audio_dropped() const;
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
