#include "runtime/stream/pipeline_offline.h"

#include "runtime/stream/sample_guard.h"
#include "runtime/stream/scheduler_model.h"

namespace motus {

namespace {
OfflineSettings scheduler_settings(const PipelineOptions& o, const SamplerSettings& sampler) {
  OfflineSettings s;
  s.plan = o.offline;
  s.batch = o.offline_batch;
  s.sampler = sampler;
  s.seed = o.seed;
  return s;
}
}  // namespace

OfflinePipeline::OfflinePipeline(WindowModel& model, const PipelineOptions& opt, const SamplerSettings& sampler,
                                 double smooth_hz)
    : ModePipeline(publisher_settings(opt, smooth_hz), model.emotions(),
                   [this](const TimedPose& tp) {
                     MouthState m;
                     lips_.get(tp.frame, m);  // each frame's mouth from its own stretch of speech
                     return m;
                   }),
      guard_audio_(opt.guard_audio),
      guidance_(sampler.guidance),
      smooth_hz_(smooth_hz),
      sched_(model, scheduler_settings(opt, sampler), [this](TimedPose&& tp) { pub_.publish(std::move(tp)); }) {
  sched_.set_style(opt.emotion, opt.identity);
  pub_.set_emotion(opt.emotion);
}

void OfflinePipeline::take_features() {
  frames_tmp_.clear();
  if (extractor_.pop(frames_tmp_) > 0) sched_.add_features(frames_tmp_);
}

bool OfflinePipeline::feed(const float* samples, size_t n, int rate, double) {
  const float* data = samples;
  size_t count = n;
  // Cleaned before the resampler or the extractor could see them (guard_audio); otherwise the
  // extractor refuses a bad sample by name.
  if (guard_audio_ && !samples_clean(data, count)) {
    guarded_.assign(data, data + count);
    SampleGuardCounts g;
    guard_samples(guarded_.data(), count, g);
    nonfinite_ += g.nonfinite;
    clipped_ += g.clipped;
    data = guarded_.data();
  }
  // A new rate: the old filter's tail belongs before it.
  if (rate_.set_rate(rate, resampled_) && !resampled_.empty()) push_16k(resampled_.data(), resampled_.size());
  if (rate_.filtering()) {
    rate_.process(data, count, resampled_);
    data = resampled_.data();
    count = resampled_.size();
  }
  push_16k(data, count);
  return true;
}

void OfflinePipeline::push_16k(const float* data, size_t count) {
  extractor_.push(data, count);
  lips_.push(data, count);
  samples_ += static_cast<int64_t>(count);
  take_features();
}

void OfflinePipeline::finish() {
  // The resampler holds the last few ms of the speech in its filter.
  rate_.flush(resampled_);
  if (!resampled_.empty()) push_16k(resampled_.data(), resampled_.size());
  extractor_.finish();
  lips_.finish();
  take_features();
  sched_.finish(frame_count(samples_));
  pub_.end();
}

void OfflinePipeline::stats(PipelineStats& s) const {
  s.guidance = guidance_;
  s.smooth_lag = pub_.residual_lag_seconds();
  s.audio_nonfinite = static_cast<int64_t>(nonfinite_.load());
  s.audio_clipped = static_cast<int64_t>(clipped_.load());
  s.windows = sched_.windows();
  s.frames = sched_.frames_published();
  s.model_seconds = sched_.model_seconds();
}

}  // namespace motus
