// Canonical pose -> VMC frame. The canonical skeleton's bone names already are Unity
// HumanBodyBones names, so the mapping is one to one; only the handedness changes.
#pragma once
#include "runtime/motion/clip.h"
#include "runtime/vtuber/vmc_packet.h"

namespace motus::vtuber {

// Root/Pos carries the ground trajectory (the Hips position projected on the floor, identity
// rotation); the Hips bone carries its height above it and its world orientation; every other
// bone its rest offset and local rotation. `skel` must be the skeleton the pose was made on and
// must outlive the frame (bone names are views into it). Throws std::invalid_argument if the
// pose has the wrong bone count.
VmcFrame pose_to_vmc(const Pose& pose, const Skeleton& skel, float time);

}  // namespace motus::vtuber
