// Frame-rate conversion of a canonical clip: slerp for bone rotations, linear for the root, on
// the target rate's frame grid from frame 0 to the last source frame (the Python twin is
// motus_train.importers.resample). Tools that work at the model's 30 fps (motus complete)
// bring any capture rate there first.
#pragma once
#include "runtime/motion/clip.h"

namespace motus {

// Returns `clip` unchanged when it already runs at `fps`. Parts and meta carry over.
MotionClip resample_clip(const MotionClip& clip, double fps);

}  // namespace motus
