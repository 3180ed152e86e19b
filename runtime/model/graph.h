// The MMoFusion denoiser x̂0 = D(x_t, t, speech, style, known) as a composition of ops
// (training/EXPORT.md "Forward semantics"). The graph owns no per-call memory: every
// intermediate comes from the caller's arena, sized with scratch_bytes() at init.
#pragma once
#include <cstddef>

#include "runtime/arena.h"
#include "runtime/model/model.h"
#include "runtime/model/ops.h"

namespace motus {

struct ForwardInputs {
  int batch = 0, frames = 0;
  const float* x_t = nullptr;    // batch x frames x D, normalised
  const float* t = nullptr;      // batch, original step index 0..N-1
  const float* audio = nullptr;  // batch x frames x A, normalised
  const int* emotion = nullptr;  // batch
  const int* identity = nullptr;
  const float* keep = nullptr;  // batch: 1 conditional, 0 the unconditional style
  // Inpainting context, both or neither: known (batch x frames x D, normalised) and a per-frame
  // known flag (batch x frames, 0/1, the same for every part).
  const float* known = nullptr;
  const float* known_frame = nullptr;
};

class Graph {
 public:
  explicit Graph(const Model& model);
  // Bytes of arena one forward of this shape needs (with inpainting context or without).
  size_t scratch_bytes(int batch, int frames) const;
  // Per-worker scratch floats (attention scores) for windows of up to `frames`.
  long worker_scratch_floats(int frames) const;
  // x0 (batch x frames x D, normalised) into `out`.
  void forward(const ForwardInputs& in, float* out, Arena& arena, ops::OpContext& ctx) const;

 private:
  void encoder(const std::vector<EncoderLayerW>& layers, float* x, int B, int L, int w, int heads, int ffn,
               Arena& arena, ops::OpContext& ctx) const;
  const Model& model_;
  ops::RotaryTable rot_motion_, rot_audio_;
};

}  // namespace motus
