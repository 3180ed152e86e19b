#include "runtime/stream/live_mouth.h"

#include "runtime/stream/features.h"

namespace motus {

void LiveMouth::hear(const float* pcm, size_t n, double capture_end) {
  lips_.push(pcm, n);
  capture_end_ = capture_end;
  fresh_ = true;
}

bool LiveMouth::next(MouthState& out, double& capture) {
  lips_.update();
  out = lips_.state();
  if (!fresh_) return false;
  // Capture of the middle of the lip sync's newest window -> this pose going out.
  const double window_centre = (0.5 * LipSync::kWindow + static_cast<double>(lips_.lag_samples())) / kAudioRate;
  capture = capture_end_ - window_centre;
  out.capture_time = capture;
  fresh_ = false;
  return true;
}

}  // namespace motus
