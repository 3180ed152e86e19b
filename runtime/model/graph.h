// The MMoFusion denoiser x̂0 = D(x_t, t, speech, style, known) as a composition of ops
// (training/EXPORT.md "Forward semantics"). The graph owns no per-call memory: every
// intermediate comes from the caller's arena, sized with scratch_bytes() at init.
#pragma once
#include <cstddef>
#include <mutex>

#include "runtime/arena.h"
#include "runtime/model/model.h"
#include "runtime/model/ops.h"
#include "runtime/model/packed_linear.h"

namespace motus {

struct ForwardInputs {
  int batch = 0, frames = 0;
  const float* x_t = nullptr;    // batch x frames x D, normalised
  const float* t = nullptr;      // batch, original step index 0..N-1
  const float* audio = nullptr;  // batch x frames x A, normalised
  const int* emotion = nullptr;  // batch
  const int* identity = nullptr;
  const float* keep = nullptr;  // batch: 1 conditional, 0 the unconditional style
  const float* audio_present = nullptr;  // batch, optional: 0 replaces the speech by audio_empty
  // Inpainting context, both or neither: known (batch x frames x D, normalised) and the known
  // flags per body part (batch x frames x n_parts, 0/1).
  const float* known = nullptr;
  const float* known_part = nullptr;
};

class Graph {
 public:
  // Repacks every linear for the kernels (fp32; bf16 on demand, see prepare()).
  explicit Graph(const Model& model);
  // Whether this CPU runs `p` (fp32 always; bf16 needs AVX512_BF16).
  static bool supports(ops::Precision p);
  // Packs the weights `p` needs (an allocation: call before the steady state). Throws
  // InputError if the CPU lacks the instructions. Thread-safe and idempotent: streams sharing
  // this graph may all call it; the packing happens once.
  void prepare(ops::Precision p);
  // Bytes of arena one forward of this shape needs (with inpainting context or without).
  size_t scratch_bytes(int batch, int frames) const;
  // Per-worker scratch floats (attention scores) for windows of up to `frames`.
  long worker_scratch_floats(int frames) const;
  // x0 (batch x frames x D, normalised) into `out`.
  // bf16: the large matrix products in bf16 (fp32 accumulation); prepare(bf16) first.
  void forward(const ForwardInputs& in, float* out, Arena& arena, ops::OpContext& ctx,
               ops::Precision p = ops::Precision::fp32) const;

 public:
  struct Layer {
    ops::PackedLinear qkv, o, ff1, ff2;
    NormW ln1, ln2;
  };
 private:
  struct Packed {
    ops::PackedLinear style_to_motion, style_to_audio, time_mlp0, time_mlp2, time_to_audio;
    ops::PackedLinear motion_x, motion_known, motion_mask, audio_in, audio_to_motion;
    ops::PackedLinear fuse_q, fuse_kv, fuse_o, fuse_ff1, fuse_ff2, concat, out;
    std::vector<Layer> motion_enc, audio_enc, out_enc;
  };
  void encoder(const std::vector<Layer>& layers, float* x, int B, int L, int w, int heads, Arena& arena,
               ops::OpContext& ctx, ops::Precision p) const;
  template <class F>
  void each_linear(F&& f);
  void detail(const ForwardInputs& in, const float* te, float* out, Arena& arena) const;
  // forward()'s stages, in order (graph.cpp).
  struct Shape;
  void style_tokens(const ForwardInputs& in, const Shape& s, Arena& arena, ops::OpContext& ctx, float*& zs_m,
                    float*& zs_a) const;
  void time_tokens(const ForwardInputs& in, const Shape& s, Arena& arena, ops::OpContext& ctx, float*& zt_m,
                   float*& zt_a) const;
  float* motion_branch(const ForwardInputs& in, const Shape& s, const float* zs_m, const float* zt_m, Arena& arena,
                       ops::OpContext& ctx, ops::Precision p, ops::Precision io_p) const;
  float* audio_branch(const ForwardInputs& in, const Shape& s, const float* zs_a, const float* zt_a, Arena& arena,
                      ops::OpContext& ctx, ops::Precision p) const;
  float* fuse(const Shape& s, float* xm, const float* xa, Arena& arena, ops::OpContext& ctx, ops::Precision p) const;
  void output_stage(const Shape& s, const float* xm, const float* xa, const float* fz, float* out, Arena& arena,
                    ops::OpContext& ctx, ops::Precision p, ops::Precision io_p) const;
  const Model& model_;
  Packed pk_;
  std::mutex prepare_mu_;
  bool bf16_packed_ = false;
  int max_in_ = 0;
  ops::RotaryTable rot_motion_, rot_audio_;
};

}  // namespace motus
