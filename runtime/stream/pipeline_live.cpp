#include "runtime/stream/pipeline_live.h"

#include "runtime/clock.h"
#include "runtime/stream/features.h"

namespace motus {

LivePipeline::LivePipeline(WindowModel& model, const PipelineOptions& opt, double smooth_hz)
    // No low-pass in the publisher: the scheduler smooths ahead of publication, on the model's track.
    : ModePipeline(publisher_settings(opt, 0.0), model.emotions(), [this](const TimedPose&) { return mouth(); }),
      smooth_hz_(smooth_hz),
      sched_(
          model,
          [&] {
            LiveSettings s;
            s.plan = opt.live;
            s.sampler = opt.sampler;
            s.seed = opt.seed;
            s.playout_delay = opt.live.playout_delay;
            s.smooth_hz = smooth_hz;
            s.on_audio = [this](const float* pcm, size_t n, double capture_end) {
              lips_.push(pcm, n);
              lips_capture_ = capture_end;
              lips_fresh_ = true;
            };
            return s;
          }(),
          [this](TimedPose&& tp) { pub_.publish(std::move(tp)); }, [this] { pub_.end(); }) {
  sched_.set_style(opt.emotion, opt.identity);
  pub_.set_emotion(opt.emotion);
}

MouthState LivePipeline::mouth() {
  lips_.update();
  MouthState v = lips_.state();
  // Capture of the middle of the lip sync's newest window -> this pose going out.
  const double window_centre = (0.5 * LipSync::kWindow + static_cast<double>(lips_.lag_samples())) / kAudioRate;
  if (lips_fresh_) v.capture_time = lips_capture_ - window_centre;
  if (lips_fresh_) {
    std::lock_guard<std::mutex> lock(mouth_mu_);
    mouth_latency_.add(now_seconds() - (lips_capture_ - window_centre));
    lips_fresh_ = false;
  }
  return v;
}

void LivePipeline::stats(PipelineStats& s) const {
  {
    std::lock_guard<std::mutex> lock(mouth_mu_);
    s.mouth_latency = mouth_latency_.summary();
  }
  s.guidance = sched_.guidance();
  s.smooth_lag = sched_.smooth_lag_seconds();
  const LiveCounters c = sched_.counters();
  s.latency = sched_.latency();
  s.deadline_misses = c.misses;
  s.windows = c.windows;
  s.frames = c.frames;
  s.hold_frames = c.hold_frames;
  s.audio_dropped = static_cast<int64_t>(c.audio_dropped);
  s.audio_nonfinite = static_cast<int64_t>(c.audio_guarded.nonfinite);
  s.audio_clipped = static_cast<int64_t>(c.audio_guarded.clipped);
  s.input_capacity = static_cast<int64_t>(sched_.capacity_samples());
  s.model_seconds = c.model_seconds;
  s.playout_delay = c.playout_delay;
  s.playout_initial = c.playout_initial;
  s.playout_max = c.playout_max;
  s.window_slack_min = c.windows > 0 ? c.min_slack : 0.0;
  s.window_ms = sched_.window_times();
  s.window_budget = c.window_budget;
  s.warmup_window = c.warmup_window;
}

}  // namespace motus
