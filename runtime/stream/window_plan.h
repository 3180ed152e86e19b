// Where windows fall on the 30 Hz frame axis, for both modes. Pure arithmetic on frame
// indices (no audio, no timing), so the plan -- and therefore the output -- depends only on
// how many frames the speech has, never on how it was chunked.
#pragma once
#include <cstdint>

namespace motus {

// Offline (MMoFusion long-sequence sampling): window k covers [k*stride, k*stride + window);
// consecutive windows overlap by window - stride frames, cross-faded linearly.
struct OfflinePlan {
  int window = 300, stride = 270, blend = 30;

  int overlap() const { return window - stride; }
  int64_t start(int64_t k) const { return k * stride; }
  int64_t end(int64_t k) const { return k * stride + window; }
  // Windows needed for a clip of `total` frames (>= 1 for any total >= 1).
  int64_t windows_for(int64_t total) const;
  // Frames that are final once windows [0, k] are generated (the next window only touches
  // frames from start(k+1) on).
  int64_t final_after(int64_t k) const { return start(k + 1); }
  // Weight of window k at frame f inside the overlap [start(k), start(k)+blend) with window
  // k-1: rises linearly, never 0 or 1 inside the blend. Outside the blend: 1.
  double weight(int64_t k, int64_t f) const;
  // Throws InputError for an inconsistent plan (stride > window, blend > overlap, ...).
  void validate() const;
};

// Live: window k covers [first(k), first(k) + window). Its first `context` frames are clamped
// to the motion already committed (window 0: the idle pose), the next `hop()` frames are what
// the window commits, the last `lookahead` frames hear speech ahead and are only the source of
// the cross-fade into window k+1. Committed frames of window k: [k*hop, (k+1)*hop).
//
// The defaults are the shipped live settings, set by the latency goal (p95 <= 300 ms from capture
// to published pose, smoothing included, on 2 cores): a window's first new frame waits (hop +
// lookahead) frames for its speech, here 2 + 2 = 133 ms, leaving the rest for the extractor's
// lookahead, the model and its jitter margin (docs/live.md, "Live latency budget").
struct LivePlan {
  // 32 frames: the model trains on windows of 30 to 300 frames. At 16 its live motion came out
  // jittery and at 1.5x the speed of the same speech rendered offline (model card, "Live").
  int window = 32;    // frames the model sees at once
  int context = 28;   // frames clamped to the previous output (inpainting context)
  int lookahead = 2;  // frames generated with the speech but not published (next cross-fade)
  int blend = 2;      // cross-fade frames into each window's own frames (<= lookahead)

  int hop() const { return window - context - lookahead; }
  int64_t first(int64_t k) const { return k * hop() - context; }
  int64_t commit_begin(int64_t k) const { return k * hop(); }
  int64_t commit_end(int64_t k) const { return (k + 1) * hop(); }
  // Feature frames [first(k), needed_end(k)) must exist before window k can run.
  int64_t needed_end(int64_t k) const { return first(k) + window; }
  // Weight of window k's own frames at committed frame f (blend-in from window k-1's
  // lookahead over the first `blend` committed frames).
  double weight(int64_t k, int64_t f) const;
  void validate() const;
};

}  // namespace motus
