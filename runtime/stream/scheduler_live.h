// Live scheduling: a motion tick on the motus clock publishes the pose of frame f at
// capture(f) + playout delay (it wakes every kPollSeconds, so audio, finished windows and due
// frames are picked up within 5 ms). Windows (LivePlan) run on a model thread as soon as their speech
// has arrived, each clamped at its start to the motion already committed (inpainting) and
// cross-faded out of the previous window's lookahead. A window that is not back by the time
// its first frame is due is a deadline miss: the tick keeps publishing, easing from the last
// pose toward the idle motion, and blends back into the model's motion when the window lands.
// Its parts: LiveCapture (live_capture.h) takes the host's audio through lock-free rings, so
// capture never waits on the tick or the model; ModelWorker (model_worker.h) runs the windows;
// MotionTrack (motion_track.h) holds the committed motion, the lookahead, the recent poses and
// the output low-pass run ahead of publication; MissRecovery (miss_recovery.h) decides what a
// frame shows when its window is late; LiveMouth (live_mouth.h) is the lip sync's short path.
// This class is the tick that joins them: features, the window plan, and publication into the
// PosePublisher (root, face, sinks, queue) on this same thread. After warm-up a tick allocates
// nothing and the host's feeding thread takes no lock (tests/stream/test_live_alloc.cpp).
#pragma once
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "runtime/stream/features.h"
#include "runtime/stream/latency_stats.h"
#include "runtime/stream/live_capture.h"
#include "runtime/stream/live_idle.h"
#include "runtime/stream/live_mouth.h"
#include "runtime/stream/miss_recovery.h"
#include "runtime/stream/model_worker.h"
#include "runtime/stream/motion_track.h"
#include "runtime/stream/playout_delay.h"
#include "runtime/stream/pose_publisher.h"
#include "runtime/stream/pose_stream.h"
#include "runtime/stream/scheduler_common.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/stream/window_plan.h"

namespace motus {

struct LiveSettings {
  LivePlan plan;
  SamplerSettings sampler;
  uint64_t seed = 0;
  double playout_delay = 0;  // <= 0: derived from the plan and a warm-up window at start()
  int blend_back = 8;        // frames to blend from the held pose back into the model's motion
  double smooth_hz = 0;      // output low-pass cutoff (0 = off); set_smoothing() changes it
  size_t ring_seconds = 8;   // audio the input ring holds
};

struct LiveCounters {
  int64_t windows = 0, misses = 0, frames = 0, hold_frames = 0, skipped_windows = 0;
  double model_seconds = 0;
  // The delay in use now, where it started (the warm-up's floor, or the user's fixed delay), the
  // most it reached, and the least slack a window landed with (negative: it was late).
  double playout_delay = 0, playout_initial = 0, playout_max = 0, min_slack = 0;
  // Seconds between windows (the plan's hop), and the model's time per window measured at start
  // (0 with a fixed playout delay, which skips the warm-up): over the budget, no delay keeps up.
  double window_budget = 0, warmup_window = 0;
  uint64_t audio_dropped = 0;
  SampleGuardCounts audio_guarded;  // non-finite / out-of-range samples (sample_guard.h)
};

class LiveScheduler {
 public:
  // Poses go out through `out` on the tick thread; its end() is called when the stream ends.
  LiveScheduler(WindowModel& model, const LiveSettings& settings, PosePublisher& out);
  ~LiveScheduler();

  void start();
  // One producer thread. Never blocks, never allocates, never waits on the model. Returns how
  // many of the n samples were queued: the rest did not fit in the input ring (ring_seconds of
  // audio; at other rates, ring_seconds at 48 kHz) and are counted in LiveCounters::audio_dropped.
  // Audio at another rate than 16 kHz is queued as it comes and resampled on the tick thread
  // (from the first such push on, every push goes that way, so the order is kept). Throws
  // InputError for a rate outside Resampler's range.
  size_t push_audio(const float* samples, size_t n, double capture_time, int sample_rate = kAudioRate) {
    return capture_.push(samples, n, capture_time, sample_rate);
  }
  // Samples the input ring holds (its capacity, at 16 kHz).
  size_t capacity_samples() const { return capture_.capacity_samples(); }
  // The first failure of a scheduler thread (a sink that threw, a bug), "" when none. After a
  // failure the stream has ended: the queue is closed and finish() returns at once.
  std::string error() const;
  // Whether error() is set: one atomic load, for the host's feeding thread.
  bool failed() const { return failed_.load(std::memory_order_acquire); }
  // End of speech: blocks until every frame up to the end has been published, then stops.
  void finish();
  void set_style(int emotion, int identity) {
    // One word for the pair: a window launched during the change sees the old style or the new
    // one, never the new emotion with the old identity.
    style_.store(static_cast<uint64_t>(static_cast<uint32_t>(emotion)) << 32 | static_cast<uint32_t>(identity));
  }
  // Classifier-free guidance weight for windows launched from now on (hotkeys, host apps).
  void set_guidance(float guidance) { guidance_.store(guidance); }
  float guidance() const { return guidance_.load(); }
  // Output low-pass for frames published from now on (0 = off); the caller checks the range.
  void set_smoothing(double cutoff_hz) { smooth_request_.store(cutoff_hz); }
  // Frames the low-pass is run ahead by (<= the plan's lookahead), and the lag it leaves
  // (the filter's group delay minus the advance; negative = a slight lead).
  double smooth_lag_seconds() const { return smooth_lag_.load(); }
  LiveCounters counters() const;
  // Audio the input ring could not take: atomics only (the feeding thread reads it on a drop).
  uint64_t audio_dropped() const { return capture_.dropped(); }
  LatencySummary latency() const;
  // The model's time per window (worker wall time), as milliseconds.
  LatencySummary window_times() const;
  // Capture of the speech the mouth shows -> its pose going out.
  LatencySummary mouth_latency() const;

 private:
  void tick_main();
  void fail(const std::string& message);
  void end_stream();
  void step(double now);
  void drain_audio();
  double capture_time(int64_t frame) const;
  void take_window();
  void maybe_launch();
  void publish_due(double now);
  void publish_frame(int64_t f);
  double warm_up();
  void use_smoothing(double cutoff_hz);

  WindowModel& model_;
  LiveSettings s_;
  PosePublisher& out_;
  IdleMotion idle_;
  PlayoutDelay playout_;        // tick thread (and start())
  double reported_delay_ = -1;  // the delay last copied into counters_

  LiveCapture capture_;
  ModelWorker worker_;

  // Tick-thread state.
  FeatureExtractor extractor_;
  FeatureTrack feats_;
  EnergyTrack energy_;
  SilenceGate gate_;
  std::vector<float> frames_tmp_;
  int64_t total_ = -1;  // frames in the stream once the input is done
  int64_t next_k_ = 0;  // next window to launch
  int64_t f_pub_ = 0;   // next frame to publish
  MotionTrack track_;
  MissRecovery recovery_{s_.blend_back, idle_.base()};  // hold / blend-back / miss counting (miss_recovery.h)
  LiveMouth mouth_;
  TimedPose frame_;  // the pose going out, reused frame after frame
  Pose idle_scratch_;
  Pose last_published_;
  bool have_published_ = false;
  bool model_busy_ = false;
  std::atomic<double> smooth_request_{-1.0};
  std::atomic<double> smooth_lag_{0.0};

  // The end of the stream, and why it ended early. The tick reads the flags every poll without
  // the lock; finish() waits on the condition.
  mutable std::mutex mu_;
  std::condition_variable done_cv_;
  std::atomic<bool> stop_{false}, ended_{false}, failed_{false};
  std::string error_;  // guarded by mu_, set before failed_

  std::atomic<uint64_t> style_{0};  // emotion << 32 | identity
  std::atomic<float> guidance_{0};
  mutable std::mutex stats_mu_;  // the tick's counters and histograms, for stats readers
  LiveCounters counters_;
  LatencyStats latency_, window_ms_, mouth_latency_;
  std::thread tick_thread_;
  bool started_ = false;
};

}  // namespace motus
