// Pieces both schedulers share: the feature frames seen so far (indexed by absolute frame,
// with silence before the start and past the end), window decoding onto the motion already
// published, and per-window seeds.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/stream/features.h"
#include "runtime/stream/slot_ring.h"

namespace motus {

// One frame of features for digital silence, as the extractor computes it (so padding looks
// to the model exactly like a quiet microphone).
const std::vector<float>& silence_feature_frame();

class FeatureTrack {
 public:
  void append(const std::vector<float>& frames);  // k * kFeatureDim floats
  void finish() { finished_ = true; }
  bool finished() const { return finished_; }
  int64_t available() const { return first_ + static_cast<int64_t>(data_.size()); }
  // Copies frames [begin, begin + n) into out (n * kFeatureDim); frames before 0, past the end
  // of a finished stream, or already dropped read as silence.
  void copy(int64_t begin, int n, float* out) const;
  const float* frame(int64_t f) const;  // nullptr when not held
  // Frees frames before f (they will never be read again).
  void drop_before(int64_t f);

 private:
  using Frame = std::array<float, kFeatureDim>;
  SlotRing<Frame> data_;
  int64_t first_ = 0;
  bool finished_ = false;
};

// Per-frame log energy of the speech (for the silence gate), consumed in frame order.
class EnergyTrack {
 public:
  void append(const std::vector<float>& frames) {
    for (size_t i = kLogEnergyIndex; i < frames.size(); i += kFeatureDim) e_.push_back(frames[i]);
  }
  // Energy of frame f (frames are taken in order; silence when not held) and frees earlier ones.
  float take(int64_t f) {
    while (!e_.empty() && first_ < f) {
      e_.pop_front();
      ++first_;
    }
    if (f < first_ || e_.empty()) return silence_feature_frame()[kLogEnergyIndex];
    return e_.front();
  }

 private:
  SlotRing<float> e_;
  int64_t first_ = 0;
};

// Decodes one window's representation into poses. The root trajectory continues from
// `start` (the pose already published at the window's first frame); nullptr = origin.
std::vector<Pose> decode_window(const std::vector<float>& rep, int frames, const Pose* start);

// The same into `out` (frames poses), through `scratch`: once both have held a window, no
// allocation (the live tick's path).
void decode_window_into(const float* rep, int frames, const Pose* start, MotionClip& scratch, Pose* out);

// The representation of a run of poses (what the inpainting mask clamps).
std::vector<float> encode_poses(const std::vector<Pose>& poses);
// The same for n poses into `out` (n x kRepDim), through `scratch`.
void encode_poses_into(const Pose* poses, int n, MotionClip& scratch, float* out);

// Deterministic per-window seed (splitmix64 of the stream seed and the window index), so a
// window's noise never depends on which batch it was generated in.
uint64_t window_seed(uint64_t seed, int64_t window);

}  // namespace motus
