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
  throw ArgumentError(what, ": '" + text + "' is not a root policy (pinned or free)");
}


RootFilter::RootFilter(RootPolicy policy, double fps, double time_constant)
    : policy_(policy), alpha_(1.0 - std::exp(-1.0 / (fps * time_constant))) {
  if (!(time_constant > 0.0) || !std::isfinite(time_constant) || !(fps > 0.0))
    throw ArgumentError("root policy", ": time constant and fps must be positive");
}

void RootFilter::apply(Pose& pose) {
  if (policy_ == RootPolicy::kFree || pose.rotations.empty()) return;
  constexpr double kPi = std::numbers::pi;
  const double yaw_wrapped = heading_yaw(pose.rotations[0]);
  const double x = pose.root_position.x, z = pose.root_position.z;
  if (!started_) {
    started_ = true;
    last_yaw_ = yaw_wrapped;
    // The drift estimate starts at the camera's side (0) for the heading, so the avatar faces
    // the camera from the first frame, and at the start position for XZ.
    yaw_ = Smooth{0.0, 0.0};
    x_ = Smooth{x, x};
    z_ = Smooth{z, z};
  } else {
    // Unwrap: the model's heading turns continuously, atan2 jumps at +-pi.
    last_yaw_ += std::remainder(yaw_wrapped - std::remainder(last_yaw_, 2 * kPi), 2 * kPi);
    yaw_.step(last_yaw_, alpha_);
    x_.step(x, alpha_);
    z_.step(z, alpha_);
  }
  // Turn the whole body about the vertical axis by -drift.
  const float correction = static_cast<float>(-yaw_.drift());
  const glm::quat turn = glm::angleAxis(correction, glm::vec3(0, 1, 0));
  pose.rotations[0] = glm::normalize(turn * pose.rotations[0]);
  const glm::vec3 sway(static_cast<float>(x - x_.drift()), 0.0f, static_cast<float>(z - z_.drift()));
  const glm::vec3 turned = turn * sway;
  pose.root_position.x = turned.x;
  pose.root_position.z = turned.z;
}

}  // namespace motus
