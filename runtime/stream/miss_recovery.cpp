#include "runtime/stream/miss_recovery.h"

#include "runtime/stream/blend.h"

namespace motus {

bool MissRecovery::count(int64_t window) {
  if (window == last_missed_) return false;
  last_missed_ = window;
  return true;
}

bool MissRecovery::skipped(int64_t window) { return window > last_missed_ && count(window); }

Pose MissRecovery::next(int64_t f, const Pose* model, const Pose* last, const IdleMotion& idle, int64_t window,
                        PoseSource& source, bool& missed) {
  missed = false;
  if (model) {
    if (holding_) {
      holding_ = false;
      blend_left_ = blend_back_;
    }
    if (blend_left_ > 0) {
      const Pose held = hold_toward_idle(hold_from_, idle, f, f - hold_start_);
      const double w = smoothstep01(static_cast<double>(blend_back_ - blend_left_ + 1) / blend_back_);
      --blend_left_;
      source = PoseSource::kBlendIn;
      return blend_poses(held, *model, w);
    }
    source = PoseSource::kModel;
    return *model;
  }
  if (!holding_) {
    holding_ = true;
    hold_start_ = f;
    hold_from_ = last ? *last : idle.at(f);
    blend_left_ = 0;  // a miss during a blend holds from where the blend had got to
  }
  missed = count(window);
  source = PoseSource::kHold;
  return hold_toward_idle(hold_from_, idle, f, f - hold_start_);
}

}  // namespace motus
