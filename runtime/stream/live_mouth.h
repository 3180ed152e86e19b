// The live mouth: the lip sync's short path, on the motion tick. It hears the cleaned 16 kHz
// speech as the tick drains it (before the feature extractor) and gives each published pose
// the mouth of the newest speech, without waiting for the body's windows (the listener hears
// the voice now, so the lips must not trail it by the playout delay). No locks, no allocation:
// it is the tick's own state, and the tick records the latency it reports.
#pragma once
#include <cstddef>

#include "runtime/stream/lipsync.h"

namespace motus {

class LiveMouth {
 public:
  // Samples in order, the last one captured at `capture_end` (motus clock).
  void hear(const float* pcm, size_t n, double capture_end);
  // The mouth for the pose going out now. `capture` is when the middle of the newest window
  // it shows was captured; false when no speech arrived since the last pose (after the speech
  // ends), so there is no new latency to measure.
  bool next(MouthState& out, double& capture);

 private:
  LipSync lips_;
  double capture_end_ = 0;  // capture time of the newest sample heard
  bool fresh_ = false;      // audio arrived since the last pose
};

}  // namespace motus
