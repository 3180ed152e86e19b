// The names and limits of the library file (docs/library.md), shared by the builder and the
// loader so neither can drift from the other.
#pragma once
#include <set>
#include <string>
#include <vector>

#include "runtime/motion/representation.h"

namespace motus {

inline constexpr const char* kLibraryVersionKey = "motus.library_version";
inline constexpr const char* kLibraryHeaderKey = "motus.library";

inline constexpr const char* kTensorMotion = "motion";             // F32 [frames, kRepDim]
inline constexpr const char* kTensorSpeech = "speech";             // F32 [speech frames, kFeatureDim]
inline constexpr const char* kTensorMotionIndex = "index.motion";  // F32 [frames, kMotionDescriptorDim], scaled
inline constexpr const char* kTensorMotionScale = "index.motion_scale";  // F32 [kMotionDescriptorDim]
inline constexpr const char* kTensorSpeechScale = "index.speech_scale";  // F32 [kFeatureDim]
inline const std::set<std::string> kLibraryTensors = {kTensorMotion, kTensorSpeech, kTensorMotionIndex,
                                                      kTensorMotionScale, kTensorSpeechScale};

// Bounds a real capture stays far inside; a value past them is a damaged file, not motion.
inline constexpr float kMaxRootRate = 100.0f;      // yaw rate (rad/s), root velocity (m/s)
inline constexpr float kMaxRootHeight = 10.0f;     // m
inline constexpr float kMax6d = 1.0f + 1e-3f;      // 6D columns are unit vectors' entries
inline constexpr float kMaxFeatureMagnitude = 1e4f;
inline constexpr float kMaxScaledDescriptor = 1e4f;

// Per-column magnitude bound of a representation row.
inline std::vector<float> motion_bounds() {
  std::vector<float> b(kRepDim, kMax6d);
  b[0] = b[1] = b[2] = kMaxRootRate;
  b[3] = kMaxRootHeight;
  return b;
}

// Licence tags (SPDX) of the conversational releases, and the attribution a library carries.
struct SourceLicence {
  const char* source;
  const char* licence;
  const char* attribution;
};
inline constexpr SourceLicence kSourceLicences[] = {
    {"beat2", "CC-BY-NC-4.0",
     "BEAT / BEAT2: Liu et al., \"BEAT: A Large-Scale Semantic and Emotional Multi-Modal Dataset for Conversational "
     "Gestures Synthesis\", ECCV 2022; EMAGE (CVPR 2024) for the SMPL-X release. CC BY-NC 4.0."},
    {"beat", "CC-BY-NC-4.0",
     "BEAT: Liu et al., \"BEAT: A Large-Scale Semantic and Emotional Multi-Modal Dataset for Conversational Gestures "
     "Synthesis\", ECCV 2022. CC BY-NC 4.0."},
    {"zeggs", "CC-BY-NC-ND-4.0",
     "ZEGGS: Ghorbani et al., \"ZeroEGGS: Zero-shot Example-based Gesture Generation from Speech\", Computer "
     "Graphics Forum 2023 (Ubisoft La Forge). CC BY-NC-ND 4.0: a library holding it must not be shared."},
};

}  // namespace motus
