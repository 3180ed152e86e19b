// The avatar's face for one published pose: the VRM expression presets motus drives, weights in
// 0..1. Lip sync (the five vowels) comes from the speech itself, on a path of its own that does
// not wait for the body's model window; blinking and the emotion preset from the stream's state.
#pragma once
#include <array>
#include <cstddef>
#include <limits>

namespace motus {

enum class FacePreset : int { A, I, U, E, O, Blink, Joy, Angry, Sorrow, Fun, kCount };
inline constexpr int kFacePresets = static_cast<int>(FacePreset::kCount);

// VRM 0.x blend shape preset names (VRM 1.0 calls the vowels aa, ih, ou, ee, oh and Blink
// "blink", Joy "happy", Angry "angry", Sorrow "sad", Fun "relaxed").
inline constexpr std::array<const char*, kFacePresets> kFacePresetNames = {"A", "I", "U", "E", "O", "Blink",
                                                                          "Joy", "Angry", "Sorrow", "Fun"};
inline constexpr std::array<const char*, kFacePresets> kFacePresetNamesVrm1 = {
    "aa", "ih", "ou", "ee", "oh", "blink", "happy", "angry", "sad", "relaxed"};

// The eyes' look, as the four VRM LookAt directions (VRM 1.0: lookUp, lookDown, lookLeft,
// lookRight); Left is the avatar's own left.
enum class LookDir : int { Up, Down, Left, Right, kCount };
inline constexpr int kLookDirs = static_cast<int>(LookDir::kCount);
inline constexpr std::array<const char*, kLookDirs> kLookNames = {"LookUp", "LookDown", "LookLeft", "LookRight"};
inline constexpr std::array<const char*, kLookDirs> kLookNamesVrm1 = {"lookUp", "lookDown", "lookLeft", "lookRight"};

// How an avatar turns a look direction (degrees from the head's forward) into its eyes: VRM's
// range maps, one per direction, |angle| up to input_max giving up to output_scale (degrees of
// eye bone rotation, or an expression weight). Without an avatar's own, VRM 1.0's defaults:
// a look of 90 degrees turns eye bones 10 degrees, or shows the Look* expression at full weight.
struct LookRange {
  float input_max = 90.0f, output_scale = 1.0f;
  float map(float angle) const {
    const float a = angle < 0 ? 0.0f : angle > input_max ? input_max : angle;
    return input_max > 0 ? a / input_max * output_scale : 0.0f;
  }
};
struct LookRanges {
  LookRange horizontal_outer, horizontal_inner, vertical_down, vertical_up;
  static LookRanges bones() { return {{90, 10}, {90, 10}, {90, 10}, {90, 10}}; }
  static LookRanges expressions() { return {{90, 1}, {90, 1}, {90, 1}, {90, 1}}; }
};

struct FaceWeights {
  std::array<float, kFacePresets> w{};  // indexed by FacePreset
  bool valid = false;                   // false: no face was computed (a WindowModel test, a sink that predates it)
  // The look relative to the head, degrees (VRM LookAt's input): + yaw toward the avatar's left,
  // + pitch up (gaze.h).
  float gaze_yaw = 0, gaze_pitch = 0;
  // Live: the clock time (runtime/clock.h) the speech this mouth shows was captured, so a sink
  // can time capture -> sent for the lips alone; NaN when unknown (offline).
  double mouth_capture_time = std::numeric_limits<double>::quiet_NaN();
  float& operator[](FacePreset p) { return w[static_cast<size_t>(p)]; }
  float operator[](FacePreset p) const { return w[static_cast<size_t>(p)]; }
  float mouth_open() const { return w[0] + w[1] + w[2] + w[3] + w[4]; }
};

}  // namespace motus

namespace motus {

// The Look* expression weights (0..1, indexed by LookDir) for a face's look under `r`.
inline std::array<float, kLookDirs> look_weights(const FaceWeights& f, const LookRanges& r = LookRanges::expressions()) {
  std::array<float, kLookDirs> out{};
  auto clamp01 = [](float x) { return x < 0 ? 0.0f : x > 1 ? 1.0f : x; };
  if (f.gaze_pitch >= 0) out[0] = clamp01(r.vertical_up.map(f.gaze_pitch));
  else out[1] = clamp01(r.vertical_down.map(-f.gaze_pitch));
  if (f.gaze_yaw >= 0) out[2] = clamp01(r.horizontal_outer.map(f.gaze_yaw));
  else out[3] = clamp01(r.horizontal_outer.map(-f.gaze_yaw));
  return out;
}

// One eye's rotation for a face's look under bone ranges `r`: yaw about the head's up, pitch
// about its side, degrees (the eye turning toward the nose uses the inner range).
inline void eye_angles(const FaceWeights& f, bool left_eye, const LookRanges& r, float& yaw, float& pitch) {
  const bool inward = left_eye ? f.gaze_yaw < 0 : f.gaze_yaw > 0;  // the avatar's left eye turns in to its right
  const LookRange& h = inward ? r.horizontal_inner : r.horizontal_outer;
  yaw = f.gaze_yaw >= 0 ? h.map(f.gaze_yaw) : -h.map(-f.gaze_yaw);
  pitch = f.gaze_pitch >= 0 ? r.vertical_up.map(f.gaze_pitch) : -r.vertical_down.map(-f.gaze_pitch);
}

}  // namespace motus
