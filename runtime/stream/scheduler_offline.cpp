#include "runtime/stream/scheduler_offline.h"

#include <algorithm>
#include <chrono>

#include "runtime/error.h"
#include "runtime/motion/representation.h"
#include "runtime/stream/blend.h"

namespace motus {

OfflineScheduler::OfflineScheduler(WindowModel& model, const OfflineSettings& settings, Publish publish)
    : model_(model), s_(settings), publish_(std::move(publish)) {
  s_.plan.validate();
  if (s_.batch < 1) throw ArgumentError("offline windowing", ": batch must be >= 1");
  if (model_.rep_dim() != kRepDim)
    throw InputError("model", "motion representation has " + std::to_string(model_.rep_dim()) +
                                  " columns, this runtime expects " + std::to_string(kRepDim));
}

void OfflineScheduler::add_features(const std::vector<float>& frames) {
  feats_.append(frames);
  energy_.append(frames);
  // A full batch is ready once the features reach the end of its last window.
  while (feats_.available() >= s_.plan.end(next_window_ + s_.batch - 1)) run_batch(next_window_, s_.batch, -1);
}

void OfflineScheduler::finish(int64_t total) {
  total_ = total;
  feats_.finish();
  if (total <= 0) return;
  const int64_t n = s_.plan.windows_for(total);
  while (next_window_ < n) run_batch(next_window_, std::min<int64_t>(s_.batch, n - next_window_), total);
  publish_until(total);
  pending_.clear();
}

void OfflineScheduler::run_batch(int64_t first, int64_t count, int64_t total) {
  const OfflinePlan& p = s_.plan;
  const int W = p.window;
  std::vector<std::vector<float>> feats(count);
  std::vector<WindowRequest> reqs(count);
  for (int64_t i = 0; i < count; ++i) {
    feats[i].resize(static_cast<size_t>(W) * kFeatureDim);
    feats_.copy(p.start(first + i), W, feats[i].data());
    reqs[i].features = feats[i].data();
    reqs[i].frames = W;
    reqs[i].emotion = emotion_;
    reqs[i].identity = identity_;
    reqs[i].seed = window_seed(s_.seed, first + i);
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<float>> reps = model_.generate(reqs, s_.sampler);
  model_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  for (int64_t i = 0; i < count; ++i) {
    const int64_t k = first + i;
    const int64_t ws = p.start(k);
    // The root continues from the motion already there at this window's first frame.
    const Pose* start = nullptr;
    if (k > 0 && !pending_.empty() && ws >= pending_first_ && ws < pending_first_ + (int64_t)pending_.size())
      start = &pending_[static_cast<size_t>(ws - pending_first_)];
    std::vector<Pose> win = decode_window(reps[i], W, start);
    // Cross-fade the overlap with the previous window's tail.
    for (int64_t f = ws; f < ws + W; ++f) {
      Pose& cur = win[static_cast<size_t>(f - ws)];
      const int64_t j = f - pending_first_;
      if (k > 0 && j >= 0 && j < static_cast<int64_t>(pending_.size()))
        cur = blend_poses(pending_[static_cast<size_t>(j)], cur, p.weight(k, f));
    }
    // Everything before the next window's start is final now.
    const int64_t final_end = p.final_after(k);
    pending_ = std::move(win);
    pending_first_ = ws;
    publish_until(total >= 0 ? std::min(final_end, total) : final_end);
    ++windows_done_;
  }
  next_window_ = first + count;
  feats_.drop_before(p.start(next_window_));
}

void OfflineScheduler::publish_until(int64_t end) {
  while (published_ < end) {
    const int64_t j = published_ - pending_first_;
    if (j < 0 || j >= static_cast<int64_t>(pending_.size())) break;
    TimedPose tp;
    tp.frame = published_;
    tp.time = static_cast<double>(published_) / kFeatureFps;
    tp.capture_time = tp.time;
    tp.publish_time = tp.time;
    tp.source = PoseSource::kModel;
    const double idle_w = gate_.next(energy_.take(published_));
    tp.pose = apply_idle(pending_[static_cast<size_t>(j)], idle_, published_, idle_w);
    if (idle_w >= 1.0) tp.source = PoseSource::kIdle;
    publish_(std::move(tp));
    ++published_;
  }
}

}  // namespace motus
