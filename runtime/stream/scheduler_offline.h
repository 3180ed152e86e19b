// Offline scheduling (MMoFusion long-sequence sampling): 300-frame windows at stride 270,
// generated in batches of fixed window indices, cross-faded over 30 frames, published in frame
// order. Batches are cut by window index, not by arrival, so the output depends only on the
// speech, the style and the seed. Holds at most one batch of features and one overlap of poses.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "runtime/stream/live_idle.h"
#include "runtime/stream/pose_stream.h"
#include "runtime/stream/scheduler_common.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/stream/window_plan.h"

namespace motus {

struct OfflineSettings {
  OfflinePlan plan;
  int batch = 4;
  SamplerSettings sampler;
  uint64_t seed = 0;
};

class OfflineScheduler {
 public:
  using Publish = std::function<void(TimedPose&&)>;
  OfflineScheduler(WindowModel& model, const OfflineSettings& settings, Publish publish);

  // New feature frames (k * kFeatureDim); generates every batch they complete.
  void add_features(const std::vector<float>& frames);
  // End of speech: `total` frames in all; generates the rest and publishes every frame.
  void finish(int64_t total);
  void set_style(int emotion, int identity) { emotion_ = emotion, identity_ = identity; }

  int64_t windows() const { return windows_done_; }
  int64_t frames_published() const { return published_; }
  double model_seconds() const { return model_seconds_; }

 private:
  void run_batch(int64_t first, int64_t count, int64_t total);
  void publish_until(int64_t end);

  WindowModel& model_;
  OfflineSettings s_;
  Publish publish_;
  FeatureTrack feats_;
  EnergyTrack energy_;
  IdleMotion idle_;
  SilenceGate gate_;
  int emotion_ = 0, identity_ = 0;
  int64_t next_window_ = 0;
  int64_t windows_done_ = 0;
  int64_t published_ = 0;
  int64_t total_ = -1;
  // Poses of the last generated window from `pending_first_` on (the part the next window
  // overlaps or that is not yet published).
  std::vector<Pose> pending_;
  int64_t pending_first_ = 0;
  double model_seconds_ = 0;
};

}  // namespace motus
