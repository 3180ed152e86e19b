#include "apps/batch/render_job.h"

#include <cmath>
#include <filesystem>
#include <string>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_options.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/stream/render_offline.h"
#include "runtime/stream/root_policy.h"
#include "runtime/stream/scheduler_model.h"

namespace motus::batch {

void check_settings(const Model& model, const RenderSettings& s) {
  if (s.steps) check_steps(*s.steps);
  if (s.guidance) check_guidance(*s.guidance);
  if (s.smooth_hz) check_smooth_cutoff(*s.smooth_hz, kFeatureFps, "smooth");
  if (s.threads < 0 || s.threads > 1024) throw InputError("threads", std::to_string(s.threads) + " is outside 0..1024");
  resolve_style_name(model.config().emotions, s.emotion, "emotion");
  resolve_style_name(model.config().identities, s.identity, "identity");
  parse_root_policy(s.root, "root");
  parse_sampler(s.sampler, "sampler");
  parse_uncond(s.uncond, "uncond");
  if (!s.retrieval.empty()) parse_retrieval(s.retrieval, "retrieval");
  if (s.retrieval_strength) check_retrieval_strength(*s.retrieval_strength, "retrieval_strength");
}

RenderedMotion render_speech(std::shared_ptr<const Model> model, const std::vector<float>& pcm16k,
                             const RenderSettings& s) {
  check_settings(*model, s);
  PipelineOptions o;
  o.mode = PipelineMode::kOffline;
  o.threads = s.threads;
  o.seed = s.seed;
  o.sampler.kind = parse_sampler(s.sampler, "sampler");
  o.sampler.steps = s.steps;  // unset: the Pipeline resolves the model's
  o.sampler.guidance = s.guidance;
  o.sampler.uncond = parse_uncond(s.uncond, "uncond");
  o.smooth_hz = s.smooth_hz.value_or(-1.0);
  o.root = parse_root_policy(s.root, "root");
  o.emotion = resolve_style_name(model->config().emotions, s.emotion, "emotion");
  o.identity = resolve_style_name(model->config().identities, s.identity, "identity");
  if (!s.retrieval.empty()) o.sampler.retrieval = parse_retrieval(s.retrieval, "retrieval");
  o.sampler.retrieval_strength = s.retrieval_strength;
  std::error_code fs_ec;
  if (!s.library.empty() && !std::filesystem::is_regular_file(s.library, fs_ec))  // named outright: it must exist
    throw InputError(s.library, "no such motion library file");
  if (resolve_sampler(&model->config(), false, o.sampler).retrieval != Retrieval::Off) {
    if (s.library.empty() && o.sampler.retrieval) throw InputError("library", "retrieval needs a motion library file");
    o.exemplars = make_exemplars(model->config(), false, o.sampler, s.library, o.identity);
  }
  RenderedMotion r;
  r.clip = render_offline(std::move(model), pcm16k.data(), pcm16k.size(), o, &r.stats, {}, &r.faces);
  r.clip.meta.source = "generated";
  return r;
}

}  // namespace motus::batch
