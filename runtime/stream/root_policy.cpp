#include "runtime/stream/root_policy.h"

#include <cmath>
#include <numbers>

#include <glm/gtc/quaternion.hpp>

#include "runtime/error.h"
#include "runtime/motion/representation.h"

namespace motus {

RootPolicy parse_root_policy(const std::string& text, const std::string& what) {
  if (text == "pinned") return RootPolicy::kPinned;
  if (text == "free") return RootPolicy::kFree;
  throw InputError(what, "'" + text + "' is not a root policy (pinned or free)");
}

const char* root_policy_name(RootPolicy p) { return p == RootPolicy::kPinned ? "pinned" : "free"; }

RootFilter::RootFilter(RootPolicy policy, double fps, double time_constant)
    : policy_(policy), alpha_(1.0 - std::exp(-1.0 / (fps * time_constant))) {
  if (!(time_constant > 0.0) || !std::isfinite(time_constant) || !(fps > 0.0))
    throw InputError("root policy", "time constant and fps must be positive");
}

void RootFilter::apply(Pose& pose) {
  if (policy_ == RootPolicy::kFree || pose.rotations.empty()) return;
  constexpr double kPi = std::numbers::pi;
  const double yaw_wrapped = heading_yaw(pose.rotations[0]);
  const double x = pose.root_position.x, z = pose.root_position.z;
  if (!started_) {
    started_ = true;
    last_yaw_ = yaw_wrapped;
    // The slow part starts at the camera's side (0) for the heading, so the avatar faces the
    // camera from the first frame, and at the start position for XZ.
    low_yaw_ = 0.0;
    low_x_ = x;
    low_z_ = z;
  } else {
    // Unwrap: the model's heading turns continuously, atan2 jumps at +-pi.
    double d = yaw_wrapped - std::remainder(last_yaw_, 2 * kPi);
    d = std::remainder(d, 2 * kPi);
    last_yaw_ += d;
    low_yaw_ += alpha_ * (last_yaw_ - low_yaw_);
    low_x_ += alpha_ * (x - low_x_);
    low_z_ += alpha_ * (z - low_z_);
  }
  // Turn the whole body about the vertical axis by -drift.
  const float correction = static_cast<float>(-low_yaw_);
  const glm::quat turn = glm::angleAxis(correction, glm::vec3(0, 1, 0));
  pose.rotations[0] = glm::normalize(turn * pose.rotations[0]);
  const glm::vec3 sway(static_cast<float>(x - low_x_), 0.0f, static_cast<float>(z - low_z_));
  const glm::vec3 turned = turn * sway;
  pose.root_position.x = turned.x;
  pose.root_position.z = turned.z;
}

}  // namespace motus
