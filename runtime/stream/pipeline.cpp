#include "runtime/stream/pipeline.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/stream/face_animator.h"
#include "runtime/stream/features.h"
#include "runtime/stream/lipsync.h"
#include "runtime/stream/live_idle.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/stream/resample.h"
#include "runtime/stream/sample_guard.h"
#include "runtime/stream/scheduler_live.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/stream/scheduler_offline.h"

namespace motus {

struct Pipeline::Impl {
  PipelineOptions opt;
  std::shared_ptr<const Model> model;
  std::unique_ptr<WindowModel> wm;
  std::vector<PoseSink*> sinks;
  PoseQueue queue;
  IdleMotion idle;
  RootFilter root;
  // Offline: the low-pass with its lag taken out (pose_smoother.h). Live smooths inside the
  // scheduler, on the model's track ahead of publication (scheduler_live.h).
  AlignedPoseSmoother aligned;
  // The cutoff in use, mirrored for smoothing() and stats() on other threads.
  std::atomic<double> smooth_hz{0.0};
  std::unique_ptr<OfflineScheduler> offline;
  std::unique_ptr<LiveScheduler> live;
  // The face: live, the mouth from the newest speech the tick thread drained (lips must not wait
  // for the body's windows); offline, from each frame's own time. Both on the publishing thread.
  LipSync live_lips;
  double lips_capture = 0;  // live: capture time of the newest sample the mouth has heard
  bool lips_fresh = false;  // audio arrived since the last pose (after the speech ends, none does)
  // Live: capture of the speech the mouth shows (the middle of its window) -> its pose published.
  mutable std::mutex mouth_mu;
  LatencyStats mouth_latency;
  LipTrack offline_lips;
  FaceAnimator face_anim{opt.seed};
  std::atomic<int> face_emotion{0};  // set_style runs on the caller's thread, the face on the tick's
  // Offline feature extraction happens on the feeding thread.
  FeatureExtractor extractor;
  std::vector<float> frames_tmp;
  std::unique_ptr<Resampler> resampler;
  int resampler_rate = 0;
  std::vector<float> resampled;
  std::vector<float> guarded;  // a cleaned copy of the caller's samples, when they need one
  // Cleaned offline / before resampling (the live ring counts its own); read by stats().
  std::atomic<uint64_t> guard_nonfinite{0}, guard_clipped{0};
  int64_t samples = 0;
  int64_t frames_published = 0;
  bool started = false, finished = false;
  int emotion = 0, identity = 0;

  explicit Impl(const PipelineOptions& o)
      : opt(o), queue(o.pose_queue), root(o.root, kFeatureFps, o.root_time_constant) {}

  void publish(TimedPose&& tp) {
    root.apply(tp.pose);  // the one place every consumer's poses pass through
    if (offline) {
      aligned.push(std::move(tp), [this](TimedPose&& out) { emit(std::move(out)); });
      return;
    }
    emit(std::move(tp));
  }
  void emit(TimedPose&& tp) {
    Vowels mouth{};
    if (live) {
      mouth = live_lips.update();
      if (lips_fresh) {
        const double window_centre = 0.5 * LipSync::kWindow / kAudioRate;
        std::lock_guard<std::mutex> lock(mouth_mu);
        mouth_latency.add(now_seconds() - (lips_capture - window_centre));
        lips_fresh = false;
      }
    }
    else offline_lips.get(tp.frame, mouth);
    const int e = face_emotion.load(std::memory_order_relaxed);
    const auto& names = wm->emotions();
    tp.face = face_anim.face(tp.time, mouth, e >= 0 && e < static_cast<int>(names.size()) ? names[e] : std::string());
    for (PoseSink* s : sinks) s->on_pose(tp);
    ++frames_published;
    queue.push(std::move(tp));
  }
  void end() {
    if (offline) aligned.flush([this](TimedPose&& out) { emit(std::move(out)); });
    for (PoseSink* s : sinks) s->on_end();
    queue.close();
  }

  void setup() {
    const int max_frames = opt.mode == PipelineMode::kOffline ? opt.offline.window : opt.live.window;
    const int max_batch = opt.mode == PipelineMode::kOffline ? opt.offline_batch : 1;
    if (!wm) wm = make_generator_model(model, opt.threads, max_batch, max_frames);
    // "The model's default" (steps <= 0, guidance < 0) resolved here, for every caller: the file's
    // offline or live settings, or the runtime's constants for a WindowModel without a file.
    const bool is_live = opt.mode == PipelineMode::kLive;
    if (opt.sampler.steps <= 0) opt.sampler.steps = model ? model->config().default_steps(is_live) : default_steps(opt.mode);
    if (opt.sampler.guidance < 0) opt.sampler.guidance = model ? model->config().default_guidance(is_live) : 3.0f;  // MMoFusion's omega
    double hz = opt.smooth_hz;
    if (hz < 0) hz = model ? model->config().smooth_hz : 0.0;
    aligned = AlignedPoseSmoother(hz, kFeatureFps);
    emotion = opt.emotion;
    identity = opt.identity;
    check_style(emotion, identity);
    face_emotion = emotion;
    if (opt.mode == PipelineMode::kOffline) {
      OfflineSettings s;
      s.plan = opt.offline;
      s.batch = opt.offline_batch;
      s.sampler = opt.sampler;
      s.seed = opt.seed;
      offline = std::make_unique<OfflineScheduler>(*wm, s, [this](TimedPose&& tp) { publish(std::move(tp)); });
      offline->set_style(emotion, identity);
    } else {
      LiveSettings s;
      s.plan = opt.live;
      s.sampler = opt.sampler;
      s.seed = opt.seed;
      s.playout_delay = opt.live.playout_delay;
      s.smooth_hz = hz;
      s.on_audio = [this](const float* pcm, size_t n, double capture_end) {
        live_lips.push(pcm, n);
        lips_capture = capture_end;
        lips_fresh = true;
      };
      live = std::make_unique<LiveScheduler>(
          *wm, s, [this](TimedPose&& tp) { publish(std::move(tp)); }, [this] { end(); });
      live->set_style(emotion, identity);
    }
    smooth_hz = hz;
  }

  void check_style(int e, int i) const {
    if (e < 0 || e >= static_cast<int>(wm->emotions().size()))
      throw InputError("emotion", "index " + std::to_string(e) + " out of range (the model has " +
                                      std::to_string(wm->emotions().size()) + ")");
    if (i < 0 || i >= static_cast<int>(wm->identities().size()))
      throw InputError("identity", "index " + std::to_string(i) + " out of range (the model has " +
                                       std::to_string(wm->identities().size()) + ")");
  }
};

Pipeline::Pipeline(const PipelineOptions& options) : impl_(std::make_unique<Impl>(options)) {
  impl_->model = load_model_shared(options.model_path);
  impl_->setup();
}

Pipeline::Pipeline(std::shared_ptr<const Model> model, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(options)) {
  impl_->model = std::move(model);
  impl_->setup();
}

Pipeline::Pipeline(std::unique_ptr<WindowModel> model, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(options)) {
  impl_->wm = std::move(model);
  impl_->setup();
}

Pipeline::~Pipeline() = default;

void Pipeline::start() {
  Impl& m = *impl_;
  if (m.started) return;
  m.started = true;
  if (m.live) m.live->start();
}

bool Pipeline::feed_audio(const float* samples, size_t n, int sample_rate, double capture_time) {
  Impl& m = *impl_;
  if (m.finished) throw InputError("audio", "fed after finish()");
  if (!m.started) start();
  if (sample_rate <= 0) throw InputError("audio", "sample rate must be positive");
  if (capture_time < 0) capture_time = now_seconds() - static_cast<double>(n) / sample_rate;
  // Live, the samples go into the scheduler's ring as they are, at any rate: the tick thread
  // cleans and resamples them, so the host's (audio callback's) thread does no more than a copy.
  if (m.live) return m.live->push_audio(samples, n, capture_time, sample_rate) == n;
  const float* data = samples;
  size_t count = n;
  // Offline they are cleaned before the resampler or the extractor could see them.
  if (m.opt.guard_audio && !samples_clean(data, count)) {
    m.guarded.assign(data, data + count);
    SampleGuardCounts g;
    guard_samples(m.guarded.data(), count, g);
    m.guard_nonfinite += g.nonfinite;
    m.guard_clipped += g.clipped;
    data = m.guarded.data();
  }
  if (sample_rate != kAudioRate) {
    if (!m.resampler || m.resampler_rate != sample_rate) {
      m.resampler = std::make_unique<Resampler>(sample_rate, kAudioRate);
      m.resampler_rate = sample_rate;
    }
    m.resampled.clear();
    m.resampler->process(data, count, m.resampled, false);
    data = m.resampled.data();
    count = m.resampled.size();
  }
  m.extractor.push(data, count);
  m.offline_lips.push(data, count);
  m.samples += static_cast<int64_t>(count);
  m.frames_tmp.clear();
  if (m.extractor.pop(m.frames_tmp) > 0) m.offline->add_features(m.frames_tmp);
  return true;
}

void Pipeline::finish() {
  Impl& m = *impl_;
  if (m.finished) return;
  if (!m.started) start();
  // The resampler holds the last few ms of the speech in its filter: flush them first (live,
  // the scheduler flushes its own when it sees the end).
  if (m.resampler) {
    const float none = 0.0f;
    m.resampled.clear();
    m.resampler->process(&none, 0, m.resampled, true);
    if (!m.resampled.empty()) {
      m.extractor.push(m.resampled.data(), m.resampled.size());
      m.offline_lips.push(m.resampled.data(), m.resampled.size());
      m.samples += static_cast<int64_t>(m.resampled.size());
    }
    m.resampler.reset();
  }
  m.finished = true;
  if (m.live) {
    m.live->finish();
    return;
  }
  m.extractor.finish();
  m.offline_lips.finish();
  m.frames_tmp.clear();
  if (m.extractor.pop(m.frames_tmp) > 0) m.offline->add_features(m.frames_tmp);
  m.offline->finish(frame_count(m.samples));
  m.end();
}

bool Pipeline::poll_pose(TimedPose& out) { return impl_->queue.try_pop(out); }
bool Pipeline::wait_pose(TimedPose& out, double timeout_s) { return impl_->queue.pop_wait(out, timeout_s); }
void Pipeline::add_sink(PoseSink* sink) { impl_->sinks.push_back(sink); }

void Pipeline::set_style(int emotion, int identity) {
  Impl& m = *impl_;
  m.check_style(emotion, identity);
  m.emotion = emotion;
  m.identity = identity;
  m.face_emotion = emotion;
  if (m.live) m.live->set_style(emotion, identity);
  if (m.offline) m.offline->set_style(emotion, identity);
}

void Pipeline::set_guidance(float guidance) {
  Impl& m = *impl_;
  if (!std::isfinite(guidance) || guidance < 0.0f || guidance > kMaxGuidance) {
    char msg[96];
    std::snprintf(msg, sizeof msg, "%g is outside 0..%g", guidance, kMaxGuidance);
    throw InputError("guidance", msg);
  }
  if (!m.live) throw InputError("guidance", "can only change during a live stream (offline: set it in the options)");
  m.live->set_guidance(guidance);
}

float Pipeline::guidance() const {
  const Impl& m = *impl_;
  return m.live ? m.live->guidance() : m.opt.sampler.guidance;
}

void Pipeline::set_smoothing(double cutoff_hz) {
  Impl& m = *impl_;
  check_smooth_cutoff(cutoff_hz, kFeatureFps, "smoothing");
  if (!m.live) throw InputError("smoothing", "can only change during a live stream (offline: set it in the options)");
  m.live->set_smoothing(cutoff_hz);
  m.smooth_hz = cutoff_hz;
}

double Pipeline::smoothing() const {
  const Impl& m = *impl_;
  return m.smooth_hz.load();
}

int Pipeline::emotion_index(const std::string& s) const {
  return resolve_style_name(impl_->wm->emotions(), s, "--emotion");
}
int Pipeline::identity_index(const std::string& s) const {
  return resolve_style_name(impl_->wm->identities(), s, "--identity");
}

PipelineStats Pipeline::stats() const {
  const Impl& m = *impl_;
  PipelineStats s;
  s.poses_dropped = static_cast<int64_t>(m.queue.dropped());
  s.smooth_hz = m.smooth_hz;
  s.sampler_steps = m.opt.sampler.steps;
  {
    std::lock_guard<std::mutex> lock(m.mouth_mu);
    s.mouth_latency = m.mouth_latency.summary();
  }
  s.guidance = m.live ? m.live->guidance() : m.opt.sampler.guidance;
  s.smooth_lag = m.live ? m.live->smooth_lag_seconds() : m.aligned.residual_lag_seconds();
  s.audio_nonfinite = static_cast<int64_t>(m.guard_nonfinite.load());
  s.audio_clipped = static_cast<int64_t>(m.guard_clipped.load());
  if (m.live) {
    const LiveCounters c = m.live->counters();
    s.latency = m.live->latency();
    s.deadline_misses = c.misses;
    s.windows = c.windows;
    s.frames = c.frames;
    s.hold_frames = c.hold_frames;
    s.audio_dropped = static_cast<int64_t>(c.audio_dropped);
    s.audio_nonfinite += static_cast<int64_t>(c.audio_guarded.nonfinite);
    s.audio_clipped += static_cast<int64_t>(c.audio_guarded.clipped);
    s.input_capacity = static_cast<int64_t>(m.live->capacity_samples());
    s.model_seconds = c.model_seconds;
    s.playout_delay = c.playout_delay;
  } else if (m.offline) {
    s.windows = m.offline->windows();
    s.frames = m.offline->frames_published();
    s.model_seconds = m.offline->model_seconds();
  }
  return s;
}

std::string Pipeline::error() const { return impl_->live ? impl_->live->error() : std::string(); }

const Model* Pipeline::model() const { return impl_->model.get(); }
const PipelineOptions& Pipeline::options() const { return impl_->opt; }
const Pose& Pipeline::idle_pose() const { return impl_->idle.base(); }

}  // namespace motus
