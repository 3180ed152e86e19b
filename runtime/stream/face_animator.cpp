#include "runtime/stream/face_animator.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/quaternion.hpp>

namespace motus {
namespace {

constexpr double kClose = 0.070, kShut = 0.040, kOpen = 0.110, kReopen = 0.030, kBlink = kClose + kShut + kOpen;
constexpr double kRestPerMinute = 17, kTalkPerMinute = 20;  // the steady chance (Bentivoglio et al. 1997)
constexpr double kRefractory = 0.8, kLongestGap = 7.0;       // s between blinks
constexpr double kPauseOnset = 0.12, kPhrasePause = 0.4;     // s of quiet: a pause begins / a phrase
constexpr double kPauseBlink = 0.6, kPhraseBlink = 0.4;    // the chance of a blink there
constexpr float kTalking = 0.15f, kQuietEnough = 0.5f, kLoud = 0.55f;  // loudness

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

Blinker::Blinker(uint64_t seed) : rng_(seed ^ 0x9e3779b97f4a7c15ull) {
  // The first blink within the first few seconds of the first call, at a different time per seed.
  next_ = std::uniform_real_distribution<double>(1.0, 3.5)(rng_);
}

double Blinker::gap() {
  // A steady chance (exponential gaps) over the refractory time, never longer than kLongestGap.
  const double per_minute = talk_.quiet > 2.0 ? kRestPerMinute : kTalkPerMinute;
  const double mean = std::max(0.1, 60.0 / per_minute - kRefractory - kBlink);
  return kBlink + kRefractory + std::min(std::exponential_distribution<double>(1.0 / mean)(rng_), kLongestGap);
}

float Blinker::shape(double t) const {
  if (reopen_ >= 0) return static_cast<float>(reopen_from_ * (1.0 - smoothstep((t - reopen_) / kReopen)));
  const double u = t - start_;
  if (u < 0 || u >= kBlink) return 0.0f;
  if (u < kClose) return static_cast<float>(smoothstep(u / kClose));
  if (u < kClose + kShut) return 1.0f;
  return static_cast<float>(1.0 - smoothstep((u - kClose - kShut) / kOpen));
}

float Blinker::at(double t, float loudness, float loudness_ahead) {
  if (loudness_ahead < loudness) loudness_ahead = loudness;
  if (last_t_ < 0) next_ += t;  // the stream's clock starts where it starts
  const double dt = last_t_ < 0 ? 0.0 : std::max(0.0, t - last_t_);
  last_t_ = t;
  const bool talking = loudness > kTalking;
  talk_.step(dt, talking, kPhrasePause);
  // A pause beginning, or a phrase starting after one, brings the next blink forward: blinks
  // gather there (never inside the refractory time).
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double earliest = start_ + kBlink + kRefractory;
  if (talk_.pause_reached(kPauseOnset) && talk_.was_talking > 0.4 && u(rng_) < kPauseBlink)
    next_ = std::max(earliest, std::min(next_, t + 0.15 * u(rng_)));
  if (talking && talk_.was_quiet > kPhrasePause && u(rng_) < kPhraseBlink) next_ = std::max(earliest, std::min(next_, t));

  if (reopen_ >= 0 && t - reopen_ >= kReopen) {  // reopened: that blink is over now
    reopen_ = -1;
    start_ = t - kBlink;
  }
  if (reopen_ >= 0) return shape(t);
  if (t < start_ + kBlink) {
    // A loud syllable while the lid is down: it opens again at once.
    if (loudness > kLoud) {
      reopen_from_ = shape(t);
      reopen_ = t;
    }
    return shape(t);
  }
  // Blinks due and over between two calls happened unseen (a caller that asks rarely).
  while (next_ + kBlink <= t) {
    start_ = next_;
    next_ = start_ + gap();
  }
  if (t < next_) return 0.0f;
  if (loudness_ahead > kQuietEnough) {  // not into a loud syllable: at the next quieter moment
    next_ = t + 0.03;
    return 0.0f;
  }
  start_ = next_;  // it began when it was due, however late the caller asks
  next_ = start_ + gap();
  return shape(t);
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

void head_direction(const Pose& pose, float& yaw, float& pitch) {
  static const int head = bone_index("Head");
  const Skeleton& skel = canonical_skeleton();
  glm::quat q(1, 0, 0, 0);
  for (int b = head; b >= 0; b = skel.bones[static_cast<size_t>(b)].parent)
    if (static_cast<size_t>(b) < pose.rotations.size()) q = pose.rotations[static_cast<size_t>(b)] * q;
  const glm::vec3 fwd = q * glm::vec3(0, 0, 1);
  yaw = glm::degrees(std::atan2(fwd.x, fwd.z));
  pitch = glm::degrees(std::asin(std::clamp(fwd.y, -1.0f, 1.0f)));
}

FaceWeights FaceAnimator::face(double t, const MouthState& mouth, const std::string& emotion, const Pose* pose) {
  FaceWeights f;
  f.valid = true;
  for (int v = 0; v < 5; ++v) f.w[static_cast<size_t>(v)] = std::clamp(mouth.vowels[static_cast<size_t>(v)], 0.0f, 1.0f);
  f[FacePreset::Blink] = blink_.at(t, mouth.loudness, mouth.loudness_ahead);
  f.mouth_capture_time = mouth.capture_time;
  float head_yaw = 0, head_pitch = 0;
  if (pose && !pose->rotations.empty()) head_direction(*pose, head_yaw, head_pitch);
  gaze_.at(t, mouth.loudness, head_yaw, head_pitch, f.gaze_yaw, f.gaze_pitch);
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
