// The live pipeline: the host's audio goes straight into the live scheduler's capture rings
// (scheduler_live.h), whose motion tick publishes a pose every 1/30 s through the publisher,
// with the mouth of the newest speech it drained (live_mouth.h): the lips do not wait for the
// body's windows, and their own capture-to-publication latency is measured.
#pragma once
#include <atomic>

#include "runtime/stream/pipeline_mode.h"
#include "runtime/stream/scheduler_live.h"

namespace motus {

class LivePipeline final : public ModePipeline {
 public:
  // `opt` with its defaults resolved; `smooth_hz` the cutoff in use (run inside the scheduler).
  // `sampler`: opt.sampler resolved for the mode (the Pipeline resolves it).
  LivePipeline(WindowModel& model, const PipelineOptions& opt, const SamplerSettings& sampler, double smooth_hz);

  void start() override { sched_.start(); }  // warms the model up and starts the threads
  bool feed(const float* samples, size_t n, int rate, double capture_time) override {
    return sched_.push_audio(samples, n, capture_time, rate) == n;
  }
  void finish() override { sched_.finish(); }
  void set_style(int emotion, int identity) override {
    sched_.set_style(emotion, identity);
    pub_.set_emotion(emotion);
  }
  void set_guidance(float g) override { sched_.set_guidance(g); }
  void set_smoothing(double hz) override {
    sched_.set_smoothing(hz);
    smooth_hz_ = hz;
  }
  float guidance() const override { return sched_.guidance(); }
  double smoothing() const override { return smooth_hz_.load(); }
  void stats(PipelineStats& s) const override;
  std::string error() const override { return sched_.error(); }
  bool failed() const override { return sched_.failed(); }
  uint64_t audio_dropped() const override { return sched_.audio_dropped(); }

 private:
  std::atomic<double> smooth_hz_;
  LiveScheduler sched_;
};

}  // namespace motus
