#include "runtime/complete/completion_job.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "runtime/logger.h"

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_options.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/motion/clip_resample.h"
#include "runtime/stream/features.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/thread_pool.h"

namespace motus {

std::vector<float> timeline_features(const std::vector<float>& pcm16k, int frames, const std::string& source) {
  std::vector<float> pcm = pcm16k;
  for (size_t i = 0; i < pcm.size(); ++i)
    if (!std::isfinite(pcm[i])) throw InputError(source, "sample " + std::to_string(i) + " is not a finite number");
  const double audio_s = static_cast<double>(pcm.size()) / kAudioRate;
  const double clip_s = static_cast<double>(frames) / kFeatureFps;
  if (audio_s + 0.5 < clip_s)
    logger().info("complete: {} is {:.1f} s, the clip {:.1f} s: the rest is completed under silence", source, audio_s, clip_s);
  const size_t need = static_cast<size_t>(std::ceil(frames * static_cast<double>(kAudioRate) / kFeatureFps)) + 1;
  pcm.resize(std::max(pcm.size(), need), 0.0f);
  std::vector<float> f = extract_features(pcm.data(), pcm.size());
  f.resize(static_cast<size_t>(frames) * kFeatureDim);
  return f;
}

MotionClip run_completion(std::shared_ptr<const Model> model, const MotionClip& source, const CompletionJob& job,
                          const std::string& source_name, CompletionStats* stats, CompletionMask* mask_out) {
  if (source.frames() < 1) throw InputError(source_name, "has no frames");
  const ModelConfig& cfg = model->config();
  const MotionClip clip = resample_clip(source, cfg.fps);
  CompletionMask mask = build_mask(job.request, clip, source_name);

  CompletionOptions o;
  SamplerRequest req;
  req.kind = parse_sampler(job.sampler, "sampler");
  req.steps = job.steps;
  req.precision = ops::parse_precision(job.precision, "precision");
  req.uncond = parse_uncond(job.uncond, "uncond");
  // Without speech the model runs as the motion prior it was pretrained as: one pass, no guidance
  // (both passes would see no speech, and the guidance would only push the style).
  req.guidance = job.guidance;
  if (!req.guidance && !job.has_audio) req.guidance = 1.0f;
  if (!job.retrieval.empty()) req.retrieval = parse_retrieval(job.retrieval, "retrieval");
  if (job.retrieval_strength) {
    check_retrieval_strength(*job.retrieval_strength);
    req.retrieval_strength = job.retrieval_strength;
  }
  o.sampler = resolve_sampler(&cfg, false, req);
  attach_exemplars(o.sampler, req, job.exemplars.get());
  o.emotion = resolve_style_name(cfg.emotions, job.emotion, "emotion");
  o.identity = resolve_style_name(cfg.identities, job.identity, "identity");
  o.seed = job.seed;
  o.smooth_hz = job.smooth_hz.value_or(cfg.smooth_hz);
  o.progress = job.progress;

  const int T = static_cast<int>(mask.keep.size());
  std::vector<float> features;
  if (job.has_audio) features = timeline_features(job.pcm16k, T, job.audio_name);
  const int threads = job.threads > 0 ? job.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  ThreadPool pool(threads);
  MotionClip out = complete_motion(*model, pool, clip, mask.keep, features.empty() ? nullptr : features.data(), o, stats);
  out.meta.source = "generated";
  out.meta.file = source_name;
  if (mask_out) *mask_out = std::move(mask);
  return out;
}

}  // namespace motus
