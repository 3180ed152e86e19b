#include "runtime/stream/motion_track.h"

#include <algorithm>
#include <cmath>

#include "runtime/motion/representation.h"
#include "runtime/stream/blend.h"
#include "runtime/stream/features.h"
#include "runtime/stream/scheduler_common.h"

namespace motus {

namespace {
void copy_pose(const Pose& from, Pose& to) {
  to.root_position = from.root_position;
  to.rotations.assign(from.rotations.begin(), from.rotations.end());
}
}  // namespace

MotionTrack::MotionTrack(const LivePlan& plan, const IdleMotion& idle)
    : plan_(plan),
      idle_(idle),
      committed_(static_cast<size_t>(2 * plan.window)),
      lookahead_(static_cast<size_t>(plan.window)),
      history_(static_cast<size_t>(plan.window + 1)),
      window_(static_cast<size_t>(plan.window)),
      context_(static_cast<size_t>(plan.context)) {
  // Every pose this track will hold gets its storage now, so that no frame allocates later.
  const Pose& sized = idle.base();
  committed_.fill_free_slots(sized);
  history_.fill_free_slots(sized);
  for (std::vector<Pose>* v : {&lookahead_, &window_, &context_})
    for (Pose& p : *v) p = sized;
  start_ = smoothed_ = ahead_in_ = ahead_out_ = sized;
  clip_.resize(plan.window);
}

const Pose& MotionTrack::reference(int64_t f) const {
  if (committed(f)) return committed_[static_cast<size_t>(f - first_)];
  if (f >= history_first_ && f < history_first_ + static_cast<int64_t>(history_.size()))
    return history_[static_cast<size_t>(f - history_first_)];
  if (!history_.empty() && f >= history_first_) return history_.back();
  return idle_.base();
}

void MotionTrack::integrate(int64_t k, const float* rep) {
  const LivePlan& p = plan_;
  const int64_t first = p.first(k);
  if (first < 0)
    idle_.at_into(first, start_);
  else
    copy_pose(reference(first), start_);
  decode_window_into(rep, p.window, &start_, clip_, window_.data());
  const int64_t cb = p.commit_begin(k), ce = p.commit_end(k);
  // The committed track must be contiguous: a skipped window leaves a gap filled by what was published.
  if (committed_.empty() || end() < cb) {
    committed_.clear();
    first_ = cb;
  } else if (end() > cb) {
    committed_.truncate(static_cast<size_t>(cb - first_));
  }
  for (int64_t f = cb; f < ce; ++f) {
    const Pose& pose = window_[static_cast<size_t>(f - first)];
    Pose& slot = committed_.next_slot();
    const int64_t j = f - lookahead_first_;
    if (j >= 0 && j < lookahead_n_)
      blend_poses_into(lookahead_[static_cast<size_t>(j)], pose, p.weight(k, f), slot);
    else
      copy_pose(pose, slot);
  }
  lookahead_n_ = static_cast<int>(p.window - (ce - first));
  for (int i = 0; i < lookahead_n_; ++i) copy_pose(window_[static_cast<size_t>(ce - first + i)], lookahead_[static_cast<size_t>(i)]);
  lookahead_first_ = ce;
}

void MotionTrack::encode_context(int64_t first, int frames, float* known) {
  for (int i = 0; i < frames; ++i) {
    if (first + i < 0)
      idle_.at_into(first + i, context_[static_cast<size_t>(i)]);
    else
      copy_pose(reference(first + i), context_[static_cast<size_t>(i)]);
  }
  encode_poses_into(context_.data(), frames, clip_, known);
}

void MotionTrack::published(const Pose& pose) {
  copy_pose(pose, history_.next_slot());
  if (history_.size() > static_cast<size_t>(plan_.window)) {
    history_.pop_front();
    ++history_first_;
  }
}

void MotionTrack::drop_before(int64_t f) {
  while (!committed_.empty() && first_ < f) {
    committed_.pop_front();
    ++first_;
  }
}

void MotionTrack::set_smoothing(double cutoff_hz) {
  smoother_ = PoseSmoother(cutoff_hz, kFeatureFps);
  // Run ahead by the filter's lag, rounded, as far as the lookahead reaches.
  advance_ = std::min(static_cast<int>(std::lround(smoother_.lag_seconds() * kFeatureFps)), plan_.lookahead);
  smoothed_next_ = -1;  // restart on the next model frame
}

double MotionTrack::smooth_lag_seconds() const {
  return smoother_.enabled() ? smoother_.lag_seconds() - advance_ / static_cast<double>(kFeatureFps) : 0.0;
}

const Pose& MotionTrack::model_pose(int64_t f) {
  const Pose& raw = committed_[static_cast<size_t>(f - first_)];
  if (!smoother_.enabled()) return raw;
  // A new stretch of the track (start, or back from the miss path): the filter starts at rest
  // on it rather than ringing from where it left off.
  if (smoothed_next_ < 0 || smoothed_next_ > f + 1 + advance_ || smoothed_next_ < f || smoothed_next_ < first_) {
    smoother_.reset();
    smoothed_next_ = f;
  }
  const int64_t target = f + advance_;
  // Committed frames feed the filter for good; frames past them (the last window's lookahead,
  // replaced when the next window lands) only a copy of it.
  while (smoothed_next_ <= target && smoothed_next_ < end()) {
    copy_pose(committed_[static_cast<size_t>(smoothed_next_ - first_)], smoothed_);
    smoother_.apply(smoothed_);
    ++smoothed_next_;
  }
  if (smoothed_next_ > target) return smoothed_;
  ahead_ = smoother_;
  copy_pose(committed_.back(), ahead_in_);
  for (int64_t g = smoothed_next_; g <= target; ++g) {
    const int64_t j = g - lookahead_first_;
    // Nothing known that far (no lookahead yet): the last known frame stands in.
    if (lookahead_first_ == end() && j >= 0 && j < lookahead_n_) copy_pose(lookahead_[static_cast<size_t>(j)], ahead_in_);
    copy_pose(ahead_in_, ahead_out_);
    ahead_.apply(ahead_out_);
  }
  return ahead_out_;
}

}  // namespace motus
