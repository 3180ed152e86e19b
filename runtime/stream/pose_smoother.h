// Low-pass on the published motion. The shipped 128-wide model adds frame-to-frame shake that
// real capture does not have (hands' p99 acceleration ~15x the capture's on held-out BEAT2;
// MODEL_CARD.md, "Output smoothing"); classifier-free guidance amplifies it. Real co-speech
// gesture has almost nothing above 4 Hz: a 4 Hz low-pass takes 1-2% off the capture's gesture
// speed (7% on the most energetic ZEGGS take) while it removes most of the shake.
//
// A second-order Butterworth low-pass (flat pass band, -12 dB/octave) per channel: the root
// position and each bone's quaternion (kept on the hemisphere of the previous input so a sign
// flip is not a jump), renormalised after filtering. Causal: its price is a group delay of about
// sqrt(2) / (2 pi fc), 53 ms at 4 Hz. Offline (AlignedPoseSmoother) publishes the filtered motion
// that many frames earlier, rounded, so it lines up with the speech; live (LiveScheduler) does the
// same over the frames its windows generate past their committed ones: on held-out BEAT2 the causal
// lag alone cost BeatAlign 0.747 -> 0.724, the aligned filter keeps 0.746 (MODEL_CARD.md).
//
// Applied once to every published pose (offline by the Pipeline after the root policy, live by
// the scheduler before it); the schedulers keep conditioning the model on its own unfiltered
// motion.
#pragma once
#include <array>
#include <deque>
#include <functional>
#include <string>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/stream/pose_stream.h"

namespace motus {

class PoseSmoother {
 public:
  // cutoff_hz == 0: pass-through. Throws InputError unless 0 <= cutoff_hz < fps / 2.
  explicit PoseSmoother(double cutoff_hz = 0.0, double fps = 30.0);
  // Filters the next pose of the stream in place (poses must come in frame order). The first
  // pose passes unchanged and sets the filter's rest state, so a stream starts without a ramp.
  void apply(Pose& pose);
  void reset() { started_ = false; }
  bool enabled() const { return cutoff_ > 0.0; }
  double cutoff_hz() const { return cutoff_; }
  double fps() const { return fps_; }
  // How far the filtered motion trails its input for slow movement (the group delay at 0 Hz),
  // seconds; 0 when off.
  double lag_seconds() const { return lag_; }

 private:
  struct Channel {
    double x1, x2, y1, y2;  // direct form I history
  };
  double step(Channel& c, double x) const;
  void rest(size_t bones, const Pose& pose);

  double cutoff_, fps_;
  double lag_ = 0.0;
  std::array<double, 3> b_{}, a_{};  // a_[0] = 1
  bool started_ = false;
  std::vector<Channel> ch_;         // 3 root + 4 per bone
  std::vector<glm::quat> last_in_;  // the previous input, hemisphere-aligned
};

// The PoseSmoother with its lag taken out, for streams whose future is known (offline render,
// eval): frame f is published with the filtered pose of frame f + advance_frames() (its own frame
// number, time and source kept), once that pose exists; flush() ends the stream by holding the
// last pose for the filter's look-ahead. Poses come out in order, advance_frames() behind input.
class AlignedPoseSmoother {
 public:
  using Emit = std::function<void(TimedPose&&)>;
  explicit AlignedPoseSmoother(double cutoff_hz = 0.0, double fps = 30.0);
  void push(TimedPose&& tp, const Emit& emit);
  void flush(const Emit& emit);
  int advance_frames() const { return advance_; }
  // What is left of the lag after the advance (the rounding: -10 ms at 4 Hz, a slight lead).
  double residual_lag_seconds() const { return smoother_.lag_seconds() - advance_ / smoother_.fps(); }
  double cutoff_hz() const { return smoother_.cutoff_hz(); }

 private:
  PoseSmoother smoother_;
  int advance_;
  std::deque<TimedPose> held_;  // frames waiting for their filtered pose
  Pose last_in_;
};

// "--smooth" style values: a cutoff in Hz; throws InputError naming `what` when out of range.
void check_smooth_cutoff(double cutoff_hz, double fps, const std::string& what);

}  // namespace motus
