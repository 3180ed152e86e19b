// The rest of the face beside the mouth: blinks that belong to the speech, the eyes' gaze
// (gaze.h) and the stream's emotion shown through the matching VRM preset at a modest weight,
// eased over half a second when it changes.
//
// Blinks (a 70 ms close, 40 ms shut, 110 ms open) come about 17 a minute at rest and more in
// conversation (Bentivoglio et al. 1997: about 17 at rest, 26 talking): a steady chance, plus
// one likely as a pause begins and at the start of a phrase, where people blink most. None
// starts while the voice is loud, a loud syllable reopens a closing eye at once, and at least
// 0.8 s passes between blinks (docs/face.md, "Blinks").
#pragma once
#include <cstdint>
#include <random>
#include <string>

#include "runtime/motion/clip.h"
#include "runtime/motion/face_weights.h"
#include "runtime/stream/talk_times.h"
#include "runtime/stream/gaze.h"
#include "runtime/stream/lipsync.h"

namespace motus {

class Blinker {
 public:
  explicit Blinker(uint64_t seed = 0);
  // Eye closure (0 open, 1 shut) at `t` seconds (t must not go backwards), with the speech's
  // loudness now (MouthState::loudness; 0 = quiet, as at rest) and the loudest it will be over
  // a blink's length (offline, where the speech ahead is known; live, pass the loudness now).
  float at(double t, float loudness = 0.0f, float loudness_ahead = -1.0f);

 private:
  float shape(double t) const;  // the closure of the blink begun at start_
  double gap();                 // from one blink's start to the next one's, drawn
  std::mt19937_64 rng_;
  double last_t_ = -1;
  double start_ = -1e9;  // the current (or last) blink began here
  double next_;          // the next one is due here
  double reopen_ = -1;   // >= 0: a loud voice reopened it from here, from closure reopen_from_
  float reopen_from_ = 0;
  TalkTimes talk_;
};

// The preset (and weight) that shows an emotion of the model's table ("happy" -> Joy, ...);
// neutral and unknown names show none.
void emotion_preset(const std::string& emotion, FacePreset& preset, float& weight);

// The head's direction in the world in a canonical pose: yaw and pitch in degrees from facing
// +Z (the camera; + = toward the avatar's left, up).
void head_direction(const Pose& pose, float& yaw, float& pitch);

class FaceAnimator {
 public:
  explicit FaceAnimator(uint64_t seed = 0) : blink_(seed), gaze_(seed) {}
  // The face at stream time `t` (seconds, non-decreasing) with this mouth and emotion, the
  // head (if given: a canonical pose) turning the eyes' look against it.
  FaceWeights face(double t, const MouthState& mouth, const std::string& emotion, const Pose* pose = nullptr);
  FaceWeights face(double t, const Vowels& mouth, const std::string& emotion) {
    MouthState m;
    m.vowels = mouth;
    return face(t, m, emotion);
  }

 private:
  Blinker blink_;
  GazeAnimator gaze_;
  FaceWeights emotion_{};
  double last_t_ = -1;
};

}  // namespace motus
