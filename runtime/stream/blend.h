// Pose-space blending used at every window seam, at a style change, and on the deadline-miss
// path. Rotations are normalised-lerped on the shorter arc (cheap, smooth, and for the small
// differences at a seam indistinguishable from slerp); the root position is lerped.
#pragma once
#include "runtime/motion/clip.h"

namespace motus {

// (1 - w) * a + w * b, w in [0, 1]; a and b must have the same bone count.
Pose blend_poses(const Pose& a, const Pose& b, double w);
void blend_poses_into(const Pose& a, const Pose& b, double w, Pose& out);

// The quaternion nlerp on the shorter arc, normalised.
glm::quat nlerp_shortest(const glm::quat& a, const glm::quat& b, float w);

// Smooth 0 -> 1 ramp (cubic smoothstep) of x in [0, 1], for eases whose start and end
// velocities must be zero (blend back after a miss).
double smoothstep01(double x);

}  // namespace motus
