// The motion the avatar falls back to when there is no speech to follow or a window is late:
// a relaxed standing pose (arms down, slight elbow bend) with slow breathing and a faint head
// sway, so the avatar is never frozen. Deterministic in the frame index.
#pragma once
#include <cstdint>

#include "runtime/motion/clip.h"

namespace motus {

class IdleMotion {
 public:
  // `base` is the resting pose; a default-constructed Pose means "the built-in relaxed pose".
  explicit IdleMotion(const Pose& base = {});
  // The idle pose at 30 Hz frame `frame` (breathing applied on top of the base).
  Pose at(int64_t frame) const;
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

}  // namespace motus
