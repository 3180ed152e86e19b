#include "runtime/model/forward_plan.h"

#include <utility>

namespace motus {

double ForwardPlan::matmul_flops() const {
  double f = 0;
  for (const MatmulShape& m : matmuls) f += m.flops();
  return f;
}

double ForwardPlan::attention_flops() const {
  double f = 0;
  for (const AttentionShape& a : attentions) f += a.flops();
  return f;
}

namespace {

// Receives the plan's ops in order; one walk (walk_forward) serves the list and the FLOP count.
struct PlanVisitor {
  virtual void matmul(const MatmulShape& m) = 0;
  virtual void attention(const AttentionShape& a) = 0;

 protected:
  ~PlanVisitor() = default;
};

void walk_forward(const ModelConfig& c, int B, int T, bool inpainting, bool heavy_only, PlanVisitor& v) {
  const int L = T + 2, L3 = T + 3, d = c.d_model, a = c.audio_width, D = c.rep_dim;
  auto mm = [&](const char* stage, int M, int K, int N, int count) { v.matmul({stage, M, K, N, count}); };
  // A post-norm encoder layer: fused q|k|v, attention, o, the two FFN products.
  auto encoder = [&](const char* stage, int layers, int len, int w, int ffn, int heads) {
    for (int i = 0; i < layers; ++i) {
      mm(stage, B * len, w, 3 * w, 1);
      v.attention({stage, B, heads, w / heads, len, len});
      mm(stage, B * len, w, w, 1);
      mm(stage, B * len, w, ffn, 1);
      mm(stage, B * len, ffn, w, 1);
    }
  };
  if (!heavy_only) {
    mm("style", B, c.style_dim(), d, 1);
    mm("style", B, c.style_dim(), a, 1);
    mm("time", B, d, d, 2);
    mm("time", B, d, a, 1);
  }
  // Motion branch: x_t (and the known context) into tokens, per window, then its encoder.
  mm("motion", T, D, d, B);
  if (inpainting) {
    mm("motion", T, D, d, B);
    mm("motion", T, c.n_parts(), d, B);
  }
  encoder("motion", c.motion_layers, L, d, c.ffn, c.heads);
  // Audio branch at its own width, then up to d.
  mm("audio", T, c.audio_dim, a, B);
  encoder("audio", c.audio_layers, L, a, c.audio_ffn, c.audio_heads);
  mm("audio", B * L, a, d, 1);
  // Shared stage: motion queries attend to the speech tokens.
  mm("fuse", B * L, d, d, 1);
  mm("fuse", B * L, d, 2 * d, 1);
  v.attention({"fuse", B, c.heads, d / c.heads, L, L});
  mm("fuse", B * L, d, d, 1);
  mm("fuse", B * L, d, c.ffn, 1);
  mm("fuse", B * L, c.ffn, d, 1);
  // Output stage: the concatenated frame tokens, the output encoder, back to the representation.
  mm("output", T, 3 * d, d, B);
  encoder("output", c.out_layers, L3, d, c.ffn, c.heads);
  mm("output", T, d, D, B);
}

}  // namespace

ForwardPlan plan_forward(const ModelConfig& c, int batch, int frames, bool inpainting, bool heavy_only) {
  struct Collect : PlanVisitor {
    ForwardPlan p;
    void matmul(const MatmulShape& m) override { p.matmuls.push_back(m); }
    void attention(const AttentionShape& a) override { p.attentions.push_back(a); }
  } collect;
  walk_forward(c, batch, frames, inpainting, heavy_only, collect);
  return std::move(collect.p);
}

double forward_flops(const ModelConfig& c, int batch, int frames, bool inpainting, bool heavy_only) {
  struct Sum : PlanVisitor {
    double f = 0;
    void matmul(const MatmulShape& m) override { f += m.flops(); }
    void attention(const AttentionShape& a) override { f += a.flops(); }
  } sum;
  walk_forward(c, batch, frames, inpainting, heavy_only, sum);
  return sum.f;
}

}  // namespace motus
