// The offline pipeline: audio fed on the caller's thread becomes features (and the mouth's own
// track); every batch of windows the audio completes is generated there and then, and the poses
// go out through the publisher with the aligned low-pass. The output depends only on the samples,
// the style and the seed, never on chunking or timing.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/stream/features.h"
#include "runtime/stream/lipsync.h"
#include "runtime/stream/pipeline_mode.h"
#include "runtime/stream/resample.h"
#include "runtime/stream/scheduler_offline.h"

namespace motus {

class WindowModel;

class OfflinePipeline final : public ModePipeline {
 public:
  // `opt` with its defaults resolved; `smooth_hz` the cutoff in use.
  // `sampler`: opt.sampler resolved for the mode (the Pipeline resolves it).
  OfflinePipeline(WindowModel& model, const PipelineOptions& opt, const SamplerSettings& sampler, double smooth_hz);

  bool feed(const float* samples, size_t n, int rate, double capture_time) override;
  void finish() override;
  void set_style(int emotion, int identity) override { sched_.set_style(emotion, identity); }
  float guidance() const override { return guidance_; }
  double smoothing() const override { return smooth_hz_; }
  void stats(PipelineStats& s) const override;

 private:
  void take_features();
  // 16 kHz speech into the features, the lip sync and the sample count.
  void push_16k(const float* data, size_t count);

  const bool guard_audio_;
  const float guidance_;
  const double smooth_hz_;
  FeatureExtractor extractor_;
  LipTrack lips_;
  RateFollower rate_;
  std::vector<float> resampled_, guarded_, frames_tmp_;
  std::atomic<uint64_t> nonfinite_{0}, clipped_{0};  // read by stats() on any thread
  int64_t samples_ = 0;
  OfflineScheduler sched_;
};

}  // namespace motus
