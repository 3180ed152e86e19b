// The part of a Pipeline that differs by mode, behind one interface: OfflinePipeline
// (pipeline_offline.h) and LivePipeline (pipeline_live.h). Both own a PosePublisher, so every
// pose leaves through the same root policy, smoother, face and sinks. The Pipeline facade
// (pipeline.h) resolves the defaults and checks its callers' values before they get here.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/error.h"
#include "runtime/stream/pipeline_options.h"
#include "runtime/stream/pose_publisher.h"

namespace motus {

class ModePipeline {
 public:
  virtual ~ModePipeline() = default;
  ModePipeline(const ModePipeline&) = delete;
  ModePipeline& operator=(const ModePipeline&) = delete;

  virtual void start() {}
  // Samples at `rate` (> 0) captured at `capture_time` (motus clock); see Pipeline::feed_audio.
  virtual bool feed(const float* samples, size_t n, int rate, double capture_time) = 0;
  virtual void finish() = 0;
  // Checked by the caller against the model's tables.
  virtual void set_style(int emotion, int identity) = 0;
  // Checked by the caller; only live streams can change these once running.
  virtual void set_guidance(float) {
    throw ArgumentError("guidance", ": can only change during a live stream (offline: set it in the options)");
  }
  virtual void set_smoothing(double) {
    throw ArgumentError("smoothing", ": can only change during a live stream (offline: set it in the options)");
  }
  virtual float guidance() const = 0;
  virtual double smoothing() const = 0;
  // Fills the fields this mode knows.
  virtual void stats(PipelineStats& s) const = 0;
  virtual std::string error() const { return {}; }
  // Whether error() is set, and the input dropped so far: lock-free, for the feeding thread.
  virtual bool failed() const { return false; }
  virtual uint64_t audio_dropped() const { return 0; }

  PosePublisher& publisher() { return pub_; }
  const PosePublisher& publisher() const { return pub_; }

 protected:
  ModePipeline(const PublisherSettings& s, std::vector<std::string> emotions, PosePublisher::Mouth mouth)
      : pub_(s, std::move(emotions), std::move(mouth)) {}
  // The publisher's settings from the options; `smooth_hz` the low-pass it runs (live: 0, the
  // scheduler smooths ahead of publication).
  static PublisherSettings publisher_settings(const PipelineOptions& o, double smooth_hz) {
    PublisherSettings p;
    p.root = o.root;
    p.root_time_constant = o.root_time_constant;
    p.smooth_hz = smooth_hz;
    p.queue = o.pose_queue;
    p.seed = o.seed;
    return p;
  }

  PosePublisher pub_;
};

}  // namespace motus
