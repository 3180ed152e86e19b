// The sampler's limits and fallbacks: the one place the runtime, the CLI, the C library, the
// Python binding, hotkeys and the model loader take them from. training/motus_train/limits.py
// holds the same numbers for the PyTorch side and its export (tests/python/test_model_contract.py
// checks the two agree).
#pragma once

namespace motus {

inline constexpr int kMinSteps = 1;
inline constexpr int kMaxSteps = 1000;        // the diffusion chain MMoFusion trains with
inline constexpr float kMaxGuidance = 20.0f;  // classifier-free guidance weight, 0..20
// Retrieval strength (#32): 0 = no effect (the same output as retrieval off), 1 = the most the
// strategy applies (a hard clamp for inpaint, x0 = the exemplar at the first step for guide).
inline constexpr float kMaxRetrievalStrength = 1.0f;

// What a model file from before it carried its own sampler defaults gets (ModelConfig), and a
// model without a file (a test's WindowModel): DDIM 25 steps offline, 6 live, MMoFusion's ω 3.
inline constexpr int kFallbackOfflineSteps = 25;
inline constexpr int kFallbackLiveSteps = 6;
inline constexpr float kFallbackGuidance = 3.0f;
// Retrieval stays off unless the model file says otherwise (it becomes a default only where it
// wins the cross-validation); the strength a caller that turns it on without one gets.
inline constexpr float kFallbackRetrievalStrength = 0.5f;

}  // namespace motus
