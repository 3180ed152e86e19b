#include "runtime/stream/pipeline_live.h"

namespace motus {

LivePipeline::LivePipeline(WindowModel& model, const PipelineOptions& opt, const SamplerSettings& sampler,
                           double smooth_hz)
    // No low-pass in the publisher: the scheduler smooths ahead of publication, on the model's
    // track; no mouth callback either: the tick brings each pose's mouth.
    : ModePipeline(publisher_settings(opt, 0.0), model.emotions(), {}),
      smooth_hz_(smooth_hz),
      sched_(
          model,
          [&] {
            LiveSettings s;
            s.plan = opt.live;
            s.sampler = sampler;
            s.seed = opt.seed;
            s.playout_delay = opt.live.playout_delay;
            s.smooth_hz = smooth_hz;
            return s;
          }(),
          pub_) {
  sched_.set_style(opt.emotion, opt.identity);
  pub_.set_emotion(opt.emotion);
}

void LivePipeline::stats(PipelineStats& s) const {
  s.mouth_latency = sched_.mouth_latency();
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
