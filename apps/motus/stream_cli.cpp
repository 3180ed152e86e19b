#include "stream_cli.h"

#include "checks.h"
#include "model_path.h"

#include <cstdio>
#include <filesystem>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_limits.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/stream/features.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/stream/pose_smoother.h"

namespace motus::cli {

void add_sampler_options(CLI::App& app, StyleArgs& a, const char* steps_help, const char* guidance_help) {
  app.add_option("--model", a.model,
                 "Model weights (.safetensors); default: $MOTUS_MODEL, else the shipped model next to the executable");
  app.add_option("--steps", a.steps, steps_help);
  app.add_option("--sampler", a.sampler, "Sampler: ddim or ddpm (respaced); default: ddim")
      ->check(CLI::IsMember({"ddpm", "ddim"}));
  app.add_option("--guidance", a.guidance, guidance_help);
  app.add_option("--uncond", a.uncond,
                 "What guidance's unconditional pass drops: style (MMoFusion) or speech (speech and style); "
                 "default: the model's")
      ->check(CLI::IsMember({"style", "speech"}));
  app.add_option("--emotion", a.emotion, "Emotion name or index (the model's table)")->capture_default_str();
  app.add_option("--identity", a.identity, "Speaker identity name or index")->capture_default_str();
  app.add_option("--seed", a.seed, "Noise seed")->capture_default_str();
  app.add_option("--threads", a.threads, "Model threads (0 = all cores for render, one for live)")->capture_default_str();
  app.add_option("--precision", a.precision, "Model arithmetic: fp32 (exact) or bf16 (AVX512_BF16/AMX CPUs)")
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->capture_default_str();
  app.add_option("--retrieval", a.retrieval,
                 "Retrieval-augmented sampling: off, inpaint (soft clamp toward retrieved capture), guide (fading "
                 "pull of the estimate) or init (start from the noised capture); default: the model's (inpaint for "
                 "the shipped model; off for a speaker the library has no capture of)");
  app.add_option("--retrieval-strength", a.retrieval_strength,
                 "How strongly retrieved capture enters, 0..1 (0 = as off); default: the model's (0.5)");
  app.add_option("--library", a.library, "Motion library for retrieval (default $MOTUS_LIBRARY, else the shipped one)");
}

void apply_retrieval(SamplerRequest& r, const StyleArgs& a) {
  if (!a.retrieval.empty()) r.retrieval = parse_retrieval(a.retrieval, "--retrieval");
  if (a.retrieval_strength != -1) {
    check_retrieval_strength(a.retrieval_strength, "--retrieval-strength");
    r.retrieval_strength = a.retrieval_strength;
  }
}

void add_style_options(CLI::App& app, StyleArgs& a) {
  add_sampler_options(app, a, "Sampler steps, 1..1000; default: the model's (8 offline, 8 live for the shipped model)",
                      "Classifier-free guidance weight, 0..20 (default: the model's)");
  app.add_option("--root", a.root,
                 "Root motion: pinned (in place, facing the camera; sway kept, drift removed) or free (the model's trajectory)")
      ->check(CLI::IsMember({"pinned", "free"}))
      ->capture_default_str();
  app.add_option("--smooth", a.smooth,
                 "Low-pass on the output motion, cutoff in Hz (0 = off); default: the model's, offline or live "
                 "(the shipped model: 4 and 3; removes its frame-to-frame shake; its lag is taken out)");
}

void check_style_args(const StyleArgs& a) {
  if (a.steps != -1) check_int_range(a.steps, kMinSteps, kMaxSteps, "--steps");
  if (a.guidance != -1) check_range(a.guidance, 0, Pipeline::kMaxGuidance, "--guidance");
  check_int_range(a.threads, 0, 1024, "--threads");
  if (!(a.smooth < 0)) check_smooth_cutoff(a.smooth, kFeatureFps, "--smooth");
  SamplerRequest r;
  apply_retrieval(r, a);
  check_input_file(resolve_model_path(a.model), "model file");
  if (!a.library.empty()) check_input_file(a.library, "motion library file");
}

void apply_pipeline_options(PipelineOptions& o, const StyleArgs& a) {
  o.root = parse_root_policy(a.root);
  if (!(a.smooth < 0)) check_smooth_cutoff(a.smooth, kFeatureFps, "--smooth");
  o.smooth_hz = a.smooth;  // < 0: the model's
  o.sampler.precision = ops::parse_precision(a.precision, "--precision");
}

std::shared_ptr<const Model> configure_pipeline(PipelineOptions& o, const StyleArgs& a, PipelineMode mode) {
  check_style_args(a);
  o.mode = mode;
  o.model_path = resolve_model_path(a.model);
  o.threads = a.threads;
  o.seed = a.seed;
  o.sampler.kind = parse_sampler(a.sampler, "--sampler");
  // Not given: left unset, for the Pipeline to resolve to the model file's defaults for the mode.
  if (a.steps != -1) o.sampler.steps = a.steps;
  if (a.guidance != -1) o.sampler.guidance = a.guidance;
  o.sampler.uncond = parse_uncond(a.uncond, "--uncond");
  apply_retrieval(o.sampler, a);
  apply_pipeline_options(o, a);
  auto model = std::shared_ptr<const Model>(Model::load(o.model_path));
  const ModelConfig& cfg = model->config();
  if (resolve_sampler(&cfg, mode == PipelineMode::kLive, o.sampler).retrieval != Retrieval::Off)
    o.exemplars = make_exemplars(cfg, mode == PipelineMode::kLive, o.sampler,
                                 resolve_library_path(a.library, o.sampler.retrieval.has_value()),
                                 resolve_style_name(cfg.identities, a.identity, "--identity"));
  return model;
}

std::string smoothing_label(const PipelineStats& st) {
  if (st.smooth_hz <= 0) return "off";
  char buf[96];
  if (st.smooth_lag < 0)  // offline: the lag is taken out, to the nearest frame
    std::snprintf(buf, sizeof buf, "%g Hz low-pass, lag taken out (%.0f ms early)", st.smooth_hz, -st.smooth_lag * 1e3);
  else
    std::snprintf(buf, sizeof buf, "%g Hz low-pass, %.0f ms lag", st.smooth_hz, st.smooth_lag * 1e3);
  return buf;
}

void apply_style(Pipeline& p, const StyleArgs& a) {
  p.set_style(p.emotion_index(a.emotion), p.identity_index(a.identity));
}

}  // namespace motus::cli
