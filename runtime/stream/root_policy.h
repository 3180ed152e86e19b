// What the avatar's root does over a long stream. The model integrates the Hips heading from
// its predicted yaw rate and the XZ position from its predicted velocity, so small biases add up:
// after a minute of speech the avatar can face sideways or walk out of frame. Co-speech
// gestures and VTubers want it standing in place, facing the camera, with the body's sway kept.
//
//   kPinned: heading and XZ position are high-passed (two one-pole high-passes with time
//            constant `time_constant` s in cascade, i.e. the drift estimate 2*L(x) - L(L(x)) is
//            subtracted), so sway and turns shorter than a few seconds stay while drift does
//            not -- a steady turn or walk (the typical integration bias) leaves no residue,
//            which a single high-pass would (rate x time constant); the heading is measured from +Z (the camera's side),
//            so the avatar faces the camera on average, and the XZ sway is re-expressed in
//            the corrected heading frame (a step to the character's left stays to its left).
//   kFree:   the model's own trajectory, unchanged.
//
// Applied once, by the Pipeline, to every published pose (BVH, video, VMC, plugin, window);
// the schedulers keep conditioning the model on its own, unfiltered motion.
#pragma once
#include <string>

#include "runtime/motion/clip.h"

namespace motus {

enum class RootPolicy { kPinned, kFree };

// Seconds: drift slower than this is removed when pinned. 2 s, not 3: the one-pass model's
// root strays further (pinned, 83 s of speech: peak 0.28 m at 3 s against ft11's 0.23 m;
// 0.20 m at 2 s), and gesture sway is mostly shorter than 2 s.
inline constexpr double kPinnedRootSeconds = 2.0;

// "pinned" / "free"; throws InputError naming `what` otherwise.
RootPolicy parse_root_policy(const std::string& text, const std::string& what = "root");

class RootFilter {
 public:
  explicit RootFilter(RootPolicy policy = RootPolicy::kPinned, double fps = 30.0, double time_constant = kPinnedRootSeconds);
  // Filters the next pose of the stream in place (poses must come in frame order).
  void apply(Pose& pose);
  void reset() { started_ = false; }
  RootPolicy policy() const { return policy_; }

 private:
  RootPolicy policy_;
  // Double exponential smoothing: the slow part of a signal, tracking ramps without lag.
  struct Smooth {
    double s1 = 0, s2 = 0;
    void step(double v, double a) {
      s1 += a * (v - s1);
      s2 += a * (s1 - s2);
    }
    double drift() const { return 2 * s1 - s2; }
  };
  double alpha_;         // low-pass step per frame: 1 - exp(-1 / (fps * tau))
  bool started_ = false;
  double last_yaw_ = 0;  // the model's heading, unwrapped (rad)
  Smooth yaw_, x_, z_;
};

}  // namespace motus
