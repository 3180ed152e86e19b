// Low-pass on the published motion. The shipped 128-wide model adds frame-to-frame shake that
// real capture does not have (wrist p99 acceleration 10-20x the capture's; MODEL_CARD.md,
// "Jitter"); classifier-free guidance amplifies it. Real co-speech gesture has almost nothing
// above 4 Hz: a 4 Hz low-pass takes 1-2% off the capture's gesture speed (7% on the most
// energetic ZEGGS take) while it removes most of the shake.
//
// A second-order Butterworth low-pass (flat pass band, -12 dB/octave) per channel: the root
// position and each bone's quaternion (kept on the hemisphere of the previous input so a sign
// flip is not a jump), renormalised after filtering. Causal, so live and offline publish the
// same poses; the price is a group delay of about sqrt(2) / (2 pi fc): 56 ms at 4 Hz.
//
// Applied once, by the Pipeline, after the root policy, to every published pose; the
// schedulers keep conditioning the model on its own unfiltered motion.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "runtime/motion/clip.h"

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
  // How far the filtered motion trails its input for slow movement (the group delay at 0 Hz),
  // seconds; 0 when off.
  double lag_seconds() const { return lag_; }

 private:
  struct Channel {
    double x1, x2, y1, y2;  // direct form I history
  };
  double step(Channel& c, double x) const;
  void rest(size_t bones, const Pose& pose);

  double cutoff_;
  double lag_ = 0.0;
  std::array<double, 3> b_{}, a_{};  // a_[0] = 1
  bool started_ = false;
  std::vector<Channel> ch_;         // 3 root + 4 per bone
  std::vector<glm::quat> last_in_;  // the previous input, hemisphere-aligned
};

// "--smooth" style values: a cutoff in Hz; throws InputError naming `what` when out of range.
void check_smooth_cutoff(double cutoff_hz, double fps, const std::string& what);

}  // namespace motus
