// What a live frame shows when the model is on time and when it is not, as a pure state
// machine (no threads, no clock; the live scheduler asks once per published frame): the model's
// pose; while its motion is missing, a hold easing from the last published pose toward the idle
// pose; when the motion comes back, a short smoothstep blend from the hold into it. Each window
// that misses counts once, whether its frames were held or it was skipped unrun.
#pragma once
#include <cstdint>

#include "runtime/motion/clip.h"
#include "runtime/stream/live_idle.h"
#include "runtime/stream/pose_stream.h"

namespace motus {

class MissRecovery {
 public:
  // `sized`: a pose of the stream's skeleton, whose size the poses held here take up front.
  explicit MissRecovery(int blend_back_frames, const Pose& sized = {})
      : blend_back_(blend_back_frames), hold_from_(sized), held_(sized), idle_scratch_(sized) {}

  // Frame `f` (frames come in order). `model`: the model's pose for it, null when it is missing;
  // `last`: the pose published before it, null at the start; `window`: the window that should
  // have covered f. Sets `source` and returns the pose to show; `missed` tells whether this frame
  // began the miss of a window not counted before.
  Pose next(int64_t f, const Pose* model, const Pose* last, const IdleMotion& idle, int64_t window, PoseSource& source,
            bool& missed);
  // The same into `out` (not one of the inputs), which keeps its storage: the live tick's path.
  void next_into(int64_t f, const Pose* model, const Pose* last, const IdleMotion& idle, int64_t window,
                 PoseSource& source, bool& missed, Pose& out);
  // A window skipped unrun (every frame of it already out): true when it was not counted yet.
  bool skipped(int64_t window);

  bool holding() const { return holding_; }

 private:
  bool count(int64_t window);

  int blend_back_;
  bool holding_ = false;
  int64_t hold_start_ = 0;
  Pose hold_from_;
  Pose held_, idle_scratch_;  // the hold during a blend back, and the idle pose it eases to
  int blend_left_ = 0;
  int64_t last_missed_ = -1;
};

}  // namespace motus
