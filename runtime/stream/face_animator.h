// The rest of the face beside the mouth: automatic blinking (every 2.5-6 s at random, a 70 ms
// close, 40 ms shut, 110 ms open) and the stream's emotion shown through the matching VRM preset
// at a modest weight, eased over half a second when it changes.
#pragma once
#include <cstdint>
#include <random>
#include <string>

#include "runtime/motion/face_weights.h"
#include "runtime/stream/lipsync.h"

namespace motus {

class Blinker {
 public:
  explicit Blinker(uint64_t seed = 0);
  // Eye closure (0 open, 1 shut) at `t` seconds; t must not go backwards.
  float at(double t);

 private:
  double next_start_;
  std::mt19937_64 rng_;
};

// The preset (and weight) that shows an emotion of the model's table ("happy" -> Joy, ...);
// neutral and unknown names show none.
void emotion_preset(const std::string& emotion, FacePreset& preset, float& weight);

class FaceAnimator {
 public:
  explicit FaceAnimator(uint64_t seed = 0) : blink_(seed) {}
  // The face at stream time `t` (seconds, non-decreasing) with these vowels and emotion.
  FaceWeights face(double t, const Vowels& mouth, const std::string& emotion);

 private:
  Blinker blink_;
  FaceWeights emotion_{};
  double last_t_ = -1;
};

}  // namespace motus
