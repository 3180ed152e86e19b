#include "stream_cli.h"

#include <filesystem>

#include "runtime/error.h"

namespace motus::cli {

void add_style_options(CLI::App& app, StyleArgs& a) {
  app.add_option("--model", a.model, "Model weights (.safetensors)")->capture_default_str();
  app.add_option("--steps", a.steps, "Sampler steps; default: 25 offline, 6 live");
  // Offline defaults to DDIM 25, from the held-out steps table (assets/models/MODEL_CARD.md): gesture
  // speed within 20% of the capture (1.12) at the same BeatAlign as 1000 steps. Respaced DDPM 10
  // scores a closer speed but shrinks pose amplitude by a third on the bundled speech. Live keeps
  // DDIM 6, the setting its latency budget was measured with.
  app.add_option("--sampler", a.sampler, "Sampler: ddim or ddpm (respaced); default: ddim")
      ->check(CLI::IsMember({"ddpm", "ddim"}));
  app.add_option("--guidance", a.guidance, "Classifier-free guidance weight (default: the model's)");
  app.add_option("--emotion", a.emotion, "Emotion name or index (the model's table)")->capture_default_str();
  app.add_option("--identity", a.identity, "Speaker identity name or index")->capture_default_str();
  app.add_option("--seed", a.seed, "Noise seed")->capture_default_str();
  app.add_option("--threads", a.threads, "Model threads (0 = all cores)")->capture_default_str();
  app.add_option("--precision", a.precision, "Model arithmetic: fp32 (exact) or bf16 (AVX512_BF16/AMX CPUs)")
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->capture_default_str();
  app.add_option("--root", a.root,
                 "Root motion: pinned (in place, facing the camera; sway kept, drift removed) or free (the model's trajectory)")
      ->check(CLI::IsMember({"pinned", "free"}))
      ->capture_default_str();
}

void apply_pipeline_options(PipelineOptions& o, const StyleArgs& a) {
  o.root = parse_root_policy(a.root);
  o.sampler.precision = a.precision;
}

void apply_style(Pipeline& p, const StyleArgs& a) {
  p.set_style(p.emotion_index(a.emotion), p.identity_index(a.identity));
}

}  // namespace motus::cli
