// The motion the avatar falls back to when there is no speech to follow or a window is late:
// a relaxed standing pose (arms down, slight elbow bend) with slow breathing and a faint head
// sway, so the avatar is never frozen. Deterministic in the frame index.
#pragma once
#include <algorithm>
#include <cstdint>

#include "runtime/motion/clip.h"

namespace motus {

class IdleMotion {
 public:
  // `base` is the resting pose; a default-constructed Pose means "the built-in relaxed pose".
  explicit IdleMotion(const Pose& base = {});
  // The idle pose at 30 Hz frame `frame` (breathing applied on top of the base).
  Pose at(int64_t frame) const;
  // The same into `out`, which keeps its storage (the live tick's path: no allocation).
  void at_into(int64_t frame, Pose& out) const;
  const Pose& base() const { return base_; }

  // The built-in relaxed pose on the canonical skeleton, standing at the origin.
  static Pose relaxed_pose();

 private:
  Pose base_;
  int chest_ = -1, neck_ = -1, head_ = -1;
};

// The miss path: starting from `from` (the last pose published), eases toward the idle motion
// with time constant `tau_s`; `frames_since` is how long the hold has lasted.
Pose hold_toward_idle(const Pose& from, const IdleMotion& idle, int64_t frame, int64_t frames_since, double tau_s = 0.6);
// The same into `out` (not `from`), with `target` as scratch for the idle pose.
void hold_toward_idle_into(const Pose& from, const IdleMotion& idle, int64_t frame, int64_t frames_since, Pose& target,
                           Pose& out, double tau_s = 0.6);

}  // namespace motus

namespace motus {

// Turns long silence into the idle motion: after `hold_s` of continuous silence the pose fades
// toward idle over `fade_s`, and back to the model's motion as fast when speech resumes. A frame
// is silent when its log energy (features.h kLogEnergyIndex, natural log of mean power) is below
// `threshold` (-11.5 = about -50 dBFS). Fed once per published frame, in order.
class SilenceGate {
 public:
  explicit SilenceGate(double hold_s = 1.0, double fade_s = 0.5, float threshold = -11.5f)
      : hold_frames_(static_cast<int>(hold_s * 30)), step_(1.0 / std::max(1.0, fade_s * 30)), threshold_(threshold) {}
  // Weight of the idle motion for this frame, in [0, 1].
  double next(float log_energy) {
    silent_run_ = log_energy < threshold_ ? silent_run_ + 1 : 0;
    const double target = silent_run_ > hold_frames_ ? 1.0 : 0.0;
    w_ = target > w_ ? std::min(target, w_ + step_) : std::max(target, w_ - step_);
    return w_;
  }

 private:
  int hold_frames_;
  double step_;
  float threshold_;
  int silent_run_ = 0;
  double w_ = 0;
};

// The pose for frame `frame` with the silence gate applied (root stays where it is horizontally).
Pose apply_idle(const Pose& pose, const IdleMotion& idle, int64_t frame, double w);
// The same in place, with `target` as scratch.
void apply_idle_in_place(Pose& pose, const IdleMotion& idle, int64_t frame, double w, Pose& target);

}  // namespace motus
