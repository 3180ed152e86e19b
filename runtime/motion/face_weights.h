// The avatar's face for one published pose: the VRM expression presets motus drives, weights in
// 0..1. Lip sync (the five vowels) comes from the speech itself, on a path of its own that does
// not wait for the body's model window; blinking and the emotion preset from the stream's state.
#pragma once
#include <array>
#include <cstddef>

namespace motus {

enum class FacePreset : int { A, I, U, E, O, Blink, Joy, Angry, Sorrow, Fun, kCount };
inline constexpr int kFacePresets = static_cast<int>(FacePreset::kCount);

// VRM 0.x blend shape preset names (VRM 1.0 calls the vowels aa, ih, ou, ee, oh and Blink
// "blink", Joy "happy", Angry "angry", Sorrow "sad", Fun "relaxed").
inline constexpr std::array<const char*, kFacePresets> kFacePresetNames = {"A", "I", "U", "E", "O", "Blink",
                                                                          "Joy", "Angry", "Sorrow", "Fun"};
inline constexpr std::array<const char*, kFacePresets> kFacePresetNamesVrm1 = {
    "aa", "ih", "ou", "ee", "oh", "blink", "happy", "angry", "sad", "relaxed"};

struct FaceWeights {
  std::array<float, kFacePresets> w{};  // indexed by FacePreset
  bool valid = false;                   // false: no face was computed (a WindowModel test, a sink that predates it)
  float& operator[](FacePreset p) { return w[static_cast<size_t>(p)]; }
  float operator[](FacePreset p) const { return w[static_cast<size_t>(p)]; }
  float mouth_open() const { return w[0] + w[1] + w[2] + w[3] + w[4]; }
};

}  // namespace motus
