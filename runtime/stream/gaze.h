// Where the eyes look. Speakers meet the listener's eyes (here the camera, or a VMC receiver's
// forward) much of the time, with small saccades about the face, glance away when they pause to
// think or start a phrase, and come back as they go on (docs/face.md, "Eyes"). The eyes hold
// their target while the head moves (they turn against its quick turns, and against part of a
// turn it holds), up to their range, so in a large head turn the head leads and the eyes go with it. Output: the look direction relative to the
// head, as VRM's LookAt takes it (yaw and pitch in degrees; each avatar maps them onto its eye
// bones or Look* expressions with its own range, face_weights.h).
#pragma once
#include <cstdint>
#include <random>

#include "runtime/stream/talk_times.h"

namespace motus {

class GazeAnimator {
 public:
  explicit GazeAnimator(uint64_t seed = 0);
  // The look at stream time `t` (seconds, non-decreasing), with the speech's loudness now (0 =
  // a pause, 1 = the speaker's peak) and the head's direction in the world (yaw, pitch in
  // degrees from facing the camera; + = toward the avatar's left, up). Writes yaw/pitch relative
  // to the head.
  void at(double t, float loudness, float head_yaw, float head_pitch, float& yaw, float& pitch);

 private:
  void new_fixation(double t);
  std::mt19937_64 rng_;
  double last_t_ = -1, next_saccade_ = 0.4, glance_until_ = -1;
  TalkTimes talk_;
  float target_yaw_ = 0, target_pitch_ = 0;  // where the eyes are headed, world degrees
  float eye_yaw_ = 0, eye_pitch_ = 0;        // where they are, world degrees
  float head_yaw_mean_ = 0, head_pitch_mean_ = 0;  // where the head has settled
  bool first_ = true;
};

}  // namespace motus
