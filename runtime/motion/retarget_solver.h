// Retargeting canonical motion onto a user's avatar, one frame at a time (live-capable).
// Every mapped bone first gets the rotation that points its segment the way the canonical bone
// points while keeping the twist (exact for any rest pose, closed form). The arms are then
// refined with Ceres: hand positions relative to the chest must match the canonical ones scaled
// by the avatar's arm length (the avatar's segment proportions differ, so pure direction
// copying misplaces the hands), against direction, temporal-smoothness (previous frame), prior
// and joint-limit terms.
#pragma once
#include <memory>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/motion/retarget_skeleton.h"

namespace motus {

struct RetargetOptions {
  double w_direction = 1.0;  // per unit direction error
  double w_hand = 20.0;      // per metre of hand-position error, relative to the chest
  double w_smooth = 0.3;     // per quaternion change from the previous frame
  double w_prior = 0.05;     // per radian away from the direction-copy solution
  double w_limit = 20.0;     // per unit of joint-limit violation
  int max_iterations = 25;
};

struct RetargetFrameStats {
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
};

class Retargeter {
 public:
  // Throws motus::InputError when the avatar lacks Hips or has bad parents.
  explicit Retargeter(RetargetSkeleton avatar, RetargetOptions options = {});
  ~Retargeter();
  Retargeter(Retargeter&&) noexcept;
  Retargeter& operator=(Retargeter&&) noexcept;

  // `pose` is on the canonical skeleton. Uses the previous call's result for smoothness;
  // call reset() at a cut.
  RetargetPose solve(const Pose& pose, RetargetFrameStats* stats = nullptr);
  // The direction-copy solution alone (no Ceres), for comparison and for bones never refined.
  RetargetPose direction_copy(const Pose& pose) const;
  void reset();

  const RetargetSkeleton& avatar() const;
  // Avatar arm length / canonical arm length (chest to hand, along the bones), per side.
  double arm_scale(bool left) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace motus
