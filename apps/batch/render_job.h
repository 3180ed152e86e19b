// One offline render of a speech signal with a caller's overrides, for the front ends that render
// many clips (`motus batch`, the Python package, its Ray workers). Unset overrides are left for the
// Pipeline to resolve to the model file's defaults (pipeline.cpp is their one resolver), so a batch
// item, `motus.Model.render` and `motus render` give the same motion for the same settings.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/motion/face_weights.h"
#include "runtime/stream/pipeline_options.h"

namespace motus {
class Model;
}

namespace motus::batch {

struct RenderSettings {
  std::optional<int> steps;         // unset: the model's offline default
  std::optional<float> guidance;    // unset: the model's
  std::optional<double> smooth_hz;  // unset: the model's; 0 = off
  std::string emotion = "0", identity = "0";  // names or indices in the model's tables
  uint64_t seed = 0;
  std::string root = "pinned";      // pinned | free
  std::string sampler = "ddim";     // ddim | ddpm
  std::string uncond;               // "" = the model's, style | speech
  int threads = 1;                  // model threads for this render (0 = all cores)
  // Retrieval-augmented sampling (#32): "" = the model's (off | inpaint | guide | init); strength
  // unset = the model's; library: the file, needed (resolved by the caller) when it is on.
  std::string retrieval;
  std::optional<float> retrieval_strength;
  std::string library;
};

struct RenderedMotion {
  MotionClip clip;                 // 30 fps, canonical skeleton
  std::vector<FaceWeights> faces;  // one per frame
  PipelineStats stats;
};

// Range checks and name lookups that need no audio; throws InputError naming the setting
// ("steps", "guidance", "emotion", ...).
void check_settings(const Model& model, const RenderSettings& s);

// Mono 16 kHz speech -> the motion `motus render` publishes with these settings.
RenderedMotion render_speech(std::shared_ptr<const Model> model, const std::vector<float>& pcm16k,
                             const RenderSettings& s);

}  // namespace motus::batch
