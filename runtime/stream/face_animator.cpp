#include "runtime/stream/face_animator.h"

#include <algorithm>
#include <cmath>

namespace motus {
namespace {

constexpr double kClose = 0.070, kShut = 0.040, kOpen = 0.110;

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

Blinker::Blinker(uint64_t seed) : rng_(seed ^ 0x9e3779b97f4a7c15ull) {
  next_start_ = std::uniform_real_distribution<double>(1.0, 3.5)(rng_);
}

float Blinker::at(double t) {
  // Past the blink in progress: draw the next one.
  while (t > next_start_ + kClose + kShut + kOpen)
    next_start_ += kClose + kShut + kOpen + std::uniform_real_distribution<double>(2.5, 6.0)(rng_);
  const double u = t - next_start_;
  if (u < 0) return 0.0f;
  if (u < kClose) return static_cast<float>(smoothstep(u / kClose));
  if (u < kClose + kShut) return 1.0f;
  return static_cast<float>(1.0 - smoothstep((u - kClose - kShut) / kOpen));
}

void emotion_preset(const std::string& e, FacePreset& preset, float& weight) {
  struct Map {
    const char* name;
    FacePreset preset;
    float weight;
  };
  // Modest weights: the expression tints the face while the mouth keeps talking.
  static const Map kMap[] = {{"happy", FacePreset::Joy, 0.5f},   {"angry", FacePreset::Angry, 0.5f},
                             {"sad", FacePreset::Sorrow, 0.5f},  {"tired", FacePreset::Sorrow, 0.3f},
                             {"proud", FacePreset::Joy, 0.3f},   {"active", FacePreset::Fun, 0.4f}};
  for (const Map& m : kMap)
    if (e == m.name) {
      preset = m.preset;
      weight = m.weight;
      return;
    }
  preset = FacePreset::kCount;
  weight = 0.0f;
}

FaceWeights FaceAnimator::face(double t, const Vowels& mouth, const std::string& emotion) {
  FaceWeights f;
  f.valid = true;
  for (int v = 0; v < 5; ++v) f.w[static_cast<size_t>(v)] = std::clamp(mouth[static_cast<size_t>(v)], 0.0f, 1.0f);
  f[FacePreset::Blink] = blink_.at(t);
  FacePreset p;
  float w;
  emotion_preset(emotion, p, w);
  const double dt = last_t_ < 0 ? 1.0 : std::max(0.0, t - last_t_);
  last_t_ = t;
  const float a = static_cast<float>(1.0 - std::exp(-dt / 0.15));  // about 0.5 s to settle
  for (FacePreset q : {FacePreset::Joy, FacePreset::Angry, FacePreset::Sorrow, FacePreset::Fun}) {
    const float target = q == p ? w : 0.0f;
    emotion_[q] += (target - emotion_[q]) * a;
    f[q] = emotion_[q];
  }
  return f;
}

}  // namespace motus
