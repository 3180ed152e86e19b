// The bridge between a loaded avatar (VRM / glTF, avatar.h) and the retargeting solver
// (runtime/motion/retarget_solver.h), kept apart from the GL code: the solver wants the
// humanoid bones as a plain rigid skeleton in metres, and the renderer, which poses avatars
// from canonical poses, must show exactly what the solver produced.
#pragma once
#include "runtime/motion/clip.h"
#include "runtime/motion/retarget_skeleton.h"
#include "runtime/render/avatar.h"

namespace motus::render {

// The avatar's humanoid bones in canonical order (Hips first), each parented to its nearest
// canonical ancestor the avatar has, with rest transforms taken from the file's rest pose in
// motus space (Avatar::orientation applied; node scale folded into world distances). Optional
// bones the avatar lacks (UpperChest, toes, fingers) are left out. Throws InputError naming
// the avatar when it has no Hips.
RetargetSkeleton retarget_skeleton(const Avatar& avatar);

// A canonical pose that pose_avatar() (and so the Renderer and LiveWindow) turns into exactly
// `solved` on this avatar: every present bone's world rotation relative to its rest becomes the
// canonical bone's world rotation, and the root moves by the inverse of pose_avatar's scaling.
// `skel` is retarget_skeleton(avatar) of the avatar drawn.
Pose canonical_pose_for(const RetargetSkeleton& skel, const RetargetPose& solved);

// Every frame of `clip` solved onto the avatar in order (the solver warm-starts from the frame
// before) and written back as the canonical poses that reproduce the solution: what `motus
// render --avatar` and batch videos draw.
void fit_clip_to_avatar(MotionClip& clip, const RetargetSkeleton& skel);

}  // namespace motus::render
