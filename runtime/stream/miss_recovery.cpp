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
  Pose out;
  next_into(f, model, last, idle, window, source, missed, out);
  return out;
}

void MissRecovery::next_into(int64_t f, const Pose* model, const Pose* last, const IdleMotion& idle, int64_t window,
                             PoseSource& source, bool& missed, Pose& out) {
  missed = false;
  if (model) {
    if (holding_) {
      holding_ = false;
      blend_left_ = blend_back_;
    }
    if (blend_left_ > 0) {
      hold_toward_idle_into(hold_from_, idle, f, f - hold_start_, idle_scratch_, held_);
      const double w = smoothstep01(static_cast<double>(blend_back_ - blend_left_ + 1) / blend_back_);
      --blend_left_;
      source = PoseSource::kBlendIn;
      blend_poses_into(held_, *model, w, out);
      return;
    }
    source = PoseSource::kModel;
    out.root_position = model->root_position;
    out.rotations.assign(model->rotations.begin(), model->rotations.end());
    return;
  }
  if (!holding_) {
    holding_ = true;
    hold_start_ = f;
    if (last) {
      hold_from_.root_position = last->root_position;
      hold_from_.rotations.assign(last->rotations.begin(), last->rotations.end());
    } else {
      idle.at_into(f, hold_from_);
    }
    blend_left_ = 0;  // a miss during a blend holds from where the blend had got to
  }
  missed = count(window);
  source = PoseSource::kHold;
  hold_toward_idle_into(hold_from_, idle, f, f - hold_start_, idle_scratch_, out);
}

}  // namespace motus
