// The sampler's limits and fallbacks: the one place the runtime, the CLI, the C library, the
// Python binding, hotkeys and the model loader take them from. training/motus_train/limits.py
// holds the same numbers for the PyTorch side and its export (tests/python/test_model_contract.py
// checks the two agree).
#pragma once

namespace motus {

inline constexpr int kMinSteps = 1;
inline constexpr int kMaxSteps = 1000;        // the diffusion chain MMoFusion trains with
inline constexpr float kMaxGuidance = 20.0f;  // classifier-free guidance weight, 0..20

// What a model file from before it carried its own sampler defaults gets (ModelConfig), and a
// model without a file (a test's WindowModel): DDIM 25 steps offline, 6 live, MMoFusion's ω 3.
inline constexpr int kFallbackOfflineSteps = 25;
inline constexpr int kFallbackLiveSteps = 6;
inline constexpr float kFallbackGuidance = 3.0f;

}  // namespace motus
