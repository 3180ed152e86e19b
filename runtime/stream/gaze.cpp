#include "runtime/stream/gaze.h"

#include <algorithm>
#include <cmath>

namespace motus {
namespace {

constexpr float kSpeech = 0.15f;        // loudness above which the speaker is talking
constexpr double kThinkingPause = 0.35;  // s of quiet after speech that reads as a pause
constexpr float kEyeYaw = 30.0f, kEyePitch = 20.0f;  // how far eyes turn in the head
constexpr double kSaccadeTau = 0.012;    // s: a saccade lands in about 40 ms
constexpr double kHeadSettle = 1.5;      // s: where the head has settled, its mean over about this
constexpr float kSettledShare = 0.4f;    // the share of a settled head turn the eyes take back

}  // namespace

GazeAnimator::GazeAnimator(uint64_t seed) : rng_(seed ^ 0x2545f4914f6cdd1dull) {}

void GazeAnimator::new_fixation(double t) {
  // About the listener's face: within a few degrees of the camera, a little below more often
  // (the mouth) than above.
  std::normal_distribution<float> yaw(0.0f, 2.0f), pitch(-0.5f, 1.2f);
  target_yaw_ = std::clamp(yaw(rng_), -5.0f, 5.0f);
  target_pitch_ = std::clamp(pitch(rng_), -3.5f, 2.5f);
  // Fixations last longer at rest than while talking.
  const double lo = talk_.talk > 0 ? 0.3 : 0.6, hi = talk_.talk > 0 ? 1.4 : 2.5;
  next_saccade_ = t + std::uniform_real_distribution<double>(lo, hi)(rng_);
}

void GazeAnimator::at(double t, float loudness, float head_yaw, float head_pitch, float& yaw, float& pitch) {
  const double dt = last_t_ < 0 ? 0.0 : std::max(0.0, t - last_t_);
  last_t_ = t;
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const bool talking = loudness > kSpeech;
  talk_.step(dt, talking, kThinkingPause);
  const bool pause_began = talk_.pause_reached(kThinkingPause) && talk_.was_talking > 1.0;
  const bool phrase_began = talking && talk_.was_quiet > kThinkingPause;
  if (pause_began && u(rng_) < 0.6f) {
    // Thinking: aside and usually up or down, held through the pause (and a little after).
    const float side = u(rng_) < 0.5f ? -1.0f : 1.0f;
    target_yaw_ = side * (8.0f + 8.0f * u(rng_));
    target_pitch_ = u(rng_) < 0.6f ? -(3.0f + 5.0f * u(rng_)) : 3.0f + 4.0f * u(rng_);
    glance_until_ = t + 0.6 + 1.0 * u(rng_);
  } else if (phrase_began && u(rng_) < 0.3f) {
    // Starting a phrase: a brief look away, then back.
    target_yaw_ = (u(rng_) < 0.5f ? -1.0f : 1.0f) * (5.0f + 6.0f * u(rng_));
    target_pitch_ = -2.0f - 4.0f * u(rng_);
    glance_until_ = t + 0.4 + 0.4 * u(rng_);
  } else if (glance_until_ >= 0 && t > glance_until_ && (talking || talk_.quiet > 1.5)) {
    glance_until_ = -1;  // back to the listener
    new_fixation(t);
  } else if (glance_until_ < 0 && t >= next_saccade_) {
    new_fixation(t);
  }
  const float a = static_cast<float>(1.0 - std::exp(-dt / kSaccadeTau));
  eye_yaw_ += (target_yaw_ - eye_yaw_) * a;
  eye_pitch_ += (target_pitch_ - eye_pitch_) * a;
  // In the head: the eyes hold their target against the head's quick turns (all of the turn
  // away from its recent mean) but only against part of where it has settled: a head held
  // turned or bowed carries the look with it, as people's does, so the eyes do not sit at the
  // edge of their sockets.
  const float h = static_cast<float>(1.0 - std::exp(-dt / kHeadSettle));
  if (first_) head_yaw_mean_ = head_yaw, head_pitch_mean_ = head_pitch, first_ = false;
  head_yaw_mean_ += (head_yaw - head_yaw_mean_) * h;
  head_pitch_mean_ += (head_pitch - head_pitch_mean_) * h;
  const float turn_yaw = head_yaw - head_yaw_mean_ + kSettledShare * head_yaw_mean_;
  const float turn_pitch = head_pitch - head_pitch_mean_ + kSettledShare * head_pitch_mean_;
  yaw = std::clamp(eye_yaw_ - turn_yaw, -kEyeYaw, kEyeYaw);
  pitch = std::clamp(eye_pitch_ - turn_pitch, -kEyePitch, kEyePitch);
}

}  // namespace motus
