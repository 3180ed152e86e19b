// The live stream's motion, on the tick thread: the committed model frames (each window's
// commit range, cross-faded out of the previous window's lookahead), that lookahead, the poses
// published lately (what a window's context and a hold continue from), and the output low-pass
// run ahead of publication: frame f goes out with the filtered pose of frame f + advance, the
// frames past the committed ones coming from the lookahead, so the filter's lag is taken out as
// offline does (pose_smoother.h). Every frame lives in a slot sized once (slot_ring.h), so after
// the first windows no call here allocates.
#pragma once
#include <cstdint>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/stream/live_idle.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/stream/slot_ring.h"
#include "runtime/stream/window_plan.h"

namespace motus {

class MotionTrack {
 public:
  MotionTrack(const LivePlan& plan, const IdleMotion& idle);

  // Window k's motion (window x kRepDim, de-normalised) joins the track: its commit range is
  // committed, the rest becomes the lookahead.
  void integrate(int64_t k, const float* rep);
  // The inpainting context of a window starting at `first`: `frames` poses as the track knows
  // them (idle before the stream's start), encoded into `known` (frames x kRepDim).
  void encode_context(int64_t first, int frames, float* known);

  bool committed(int64_t f) const { return f >= first_ && f < end(); }
  // Frame f's model pose (committed(f)), through the low-pass when it is on. Valid until the
  // next call that changes the track.
  const Pose& model_pose(int64_t f);
  // The pose published for the next frame (before the silence gate): the context and holds
  // continue from it.
  void published(const Pose& pose);
  // Committed frames before f are no longer needed.
  void drop_before(int64_t f);

  // The output low-pass from now on (0 = off); the caller checks the range.
  void set_smoothing(double cutoff_hz);
  // The frames it runs ahead by (<= the lookahead) and the lag left (seconds).
  int smooth_advance() const { return advance_; }
  double smooth_lag_seconds() const;

 private:
  int64_t end() const { return first_ + static_cast<int64_t>(committed_.size()); }
  const Pose& reference(int64_t f) const;

  LivePlan plan_;
  const IdleMotion& idle_;
  SlotRing<Pose> committed_;  // frames [first_, end())
  int64_t first_ = 0;
  std::vector<Pose> lookahead_;  // lookahead_n_ frames from lookahead_first_
  int lookahead_n_ = 0;
  int64_t lookahead_first_ = 0;
  SlotRing<Pose> history_;  // recently published poses, frames [history_first_, ...)
  int64_t history_first_ = 0;
  // Scratch, sized for a window.
  std::vector<Pose> window_;
  std::vector<Pose> context_;
  Pose start_;
  MotionClip clip_;
  // The low-pass: smoother_ has taken the committed track up to frame smoothed_next_ - 1;
  // smoothed_ is its output there; ahead_ is a copy run over the lookahead.
  PoseSmoother smoother_, ahead_;
  int advance_ = 0;
  int64_t smoothed_next_ = -1;
  Pose smoothed_, ahead_in_, ahead_out_;
};

}  // namespace motus
