// Canonical pose -> VMC frame. The canonical skeleton's bone names already are Unity
// HumanBodyBones names, so the mapping is one to one; only the handedness changes.
#pragma once
#include "runtime/motion/clip.h"
#include "runtime/motion/retarget_skeleton.h"
#include "runtime/vtuber/vmc_packet.h"

namespace motus::vtuber {

// Root/Pos carries the ground trajectory (the Hips position projected on the floor, identity
// rotation); the Hips bone carries its height above it and its world orientation; every other
// bone its rest offset and local rotation. `skel` must be the skeleton the pose was made on and
// must outlive the frame (bone names are views into it). Throws std::invalid_argument if the
// pose has the wrong bone count.
VmcFrame pose_to_vmc(const Pose& pose, const Skeleton& skel, float time);

// A frame retargeted onto the user's avatar (retarget_solver.h): the same layout, but only the
// bones the avatar has, each with the avatar's own rest offset and its solved local rotation
// (which replaces the avatar's rest rotation: what a receiver showing that avatar applies to
// its bone transforms), in Unity's axes as the receiver loaded that avatar (VRM 0.x files face
// -Z: their offsets and rotations are turned back, so the Hips face the receiver's forward and
// left stays left, as in the plain stream). `avatar` must outlive the frame. Throws std::invalid_argument on a
// rotation count that does not match.
VmcFrame retargeted_to_vmc(const RetargetPose& pose, const RetargetSkeleton& avatar, float time);

// The avatar's LeftEye / RightEye bones (when it looks by bone: avatar.eyes) turned for `face`'s
// look by its own ranges, in the same form as retargeted_to_vmc's bones; nothing otherwise.
void add_retargeted_eyes(VmcFrame& frame, const RetargetSkeleton& avatar, const FaceWeights& face);

}  // namespace motus::vtuber
