// `motus complete IN OUT.bvh`: masked motion completion (runtime/complete/completion.h) from the
// command line: in-betweening (--fill), prediction (--extend), body parts (--parts,
// --missing-parts auto), each optionally under speech (--audio). Input: anything `motus convert`
// reads; output: canonical-skeleton BVH at the model's 30 fps.
#include <cmath>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>

#include "checks.h"
#include "cli.h"
#include "model_path.h"
#include "progress.h"
#include "runtime/complete/completion.h"
#include "runtime/complete/completion_job.h"
#include "runtime/complete/completion_request.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/clip_resample.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/thread_pool.h"
#include "stream_cli.h"

namespace {

struct CompleteArgs {
  std::string in, out, audio, up = "y", missing;
  std::vector<std::string> fill;
  std::string parts;
  double extend = 0;
  motus::cli::StyleArgs style;
};

std::string parts_list(const motus::PartMask& m) {
  std::string s;
  for (int p = 0; p < motus::kPartCount; ++p)
    if (m[p]) s += (s.empty() ? "" : ",") + std::string(motus::part_name(static_cast<motus::Part>(p)));
  return s.empty() ? "none" : s;
}

int run_complete(const CompleteArgs& a) {
  using namespace motus;
  if (!std::filesystem::exists(a.in)) throw InputError(a.in, "no such file");
  if (std::filesystem::path(a.out).extension() != ".bvh") throw InputError(a.out, "output must be a .bvh file");
  cli::check_output_file(a.out, "output");
  if (!a.audio.empty()) cli::check_input_file(a.audio, "--audio");
  if (!(a.extend >= 0 && a.extend <= 3600)) cli::check_range(a.extend, 0, 3600, "--extend");
  if (!a.missing.empty() && a.missing != "auto")
    throw cli::UsageError("--missing-parts: '" + a.missing + "' is not a mode (auto)");
  cli::check_style_args(a.style);
  // Requests are parsed before the input is read, so a typo costs nothing.
  CompletionRequest req;
  for (const std::string& s : a.fill) req.fills.push_back(parse_span(s, "--fill"));
  if (!a.parts.empty()) req.parts = parse_parts(a.parts, "--parts");
  req.extend_seconds = a.extend;
  req.auto_missing = a.missing == "auto";
  if (req.fills.empty() && !req.parts && req.extend_seconds <= 0 && !req.auto_missing)
    throw cli::UsageError("nothing to do: give --fill, --extend, --parts or --missing-parts auto");

  ConvertOptions copt;
  copt.up_axis = a.up == "z" ? 2 : 1;
  const MotionClip source = read_motion_file(a.in, copt);
  if (source.frames() < 1) throw InputError(a.in, "has no frames");
  const std::string model_path = cli::resolve_model_path(a.style.model);
  std::shared_ptr<const Model> model(Model::load(model_path));

  CompletionJob job;
  job.request = req;
  job.has_audio = !a.audio.empty();
  if (job.has_audio) job.pcm16k = load_audio_16k(a.audio);
  job.audio_name = a.audio;
  if (a.style.steps > 0) job.steps = a.style.steps;
  if (a.style.guidance >= 0) job.guidance = a.style.guidance;
  if (a.style.smooth >= 0) job.smooth_hz = a.style.smooth;
  job.sampler = a.style.sampler;
  job.uncond = a.style.uncond;
  job.precision = a.style.precision;
  job.emotion = a.style.emotion;
  job.identity = a.style.identity;
  job.seed = a.style.seed;
  job.threads = a.style.threads;
  job.retrieval = a.style.retrieval;
  if (a.style.retrieval_strength != -1) job.retrieval_strength = a.style.retrieval_strength;
  {
    SamplerRequest r;
    cli::apply_retrieval(r, a.style);
    if (resolve_sampler(&model->config(), false, r).retrieval != Retrieval::Off)
      job.exemplars = make_exemplars(model->config(), false, r,
                                     cli::resolve_library_path(a.style.library, r.retrieval.has_value()),
                                     resolve_style_name(model->config().identities, a.style.identity, "--identity"));
  }
  CompletionStats st;
  CompletionMask mask;
  MotionClip out;
  {
    std::optional<cli::ProgressLine> progress;  // its total is known once the mask is built
    job.progress = [&progress](int done, int all) {
      if (!progress) progress.emplace("complete: model", all, "frames");
      progress->update(done);
    };
    out = run_completion(model, source, job, a.in, &st, &mask);
  }
  const bool resampled = source.fps != model->config().fps;
  write_bvh(out, a.out);
  spdlog::info("complete: {} ({} frames at {:g} fps{}) -> {}: {} frames, {} generated ({}), {} windows, model {:.1f} s",
               a.in, source.frames(), source.fps, resampled ? ", resampled to 30" : "", a.out, out.frames(),
               st.generated, mask.summary, st.windows, st.model_seconds);
  if (req.auto_missing) spdlog::info("complete: parts the source lacks: {}", parts_list(mask.missing));
  return 0;
}

motus::cli::Command complete_cmd("complete", [](CLI::App& app) {
  auto p = std::make_shared<CompleteArgs>();
  app.description(
      "Regenerate part of a motion clip (in-betweening, continuation, missing body parts), optionally under speech; "
      "writes canonical BVH");
  app.add_option("input", p->in, "motion file (.bvh on any skeleton, .npz SMPL-X, .npy ZEGGS 9-joint)")->required();
  app.add_option("output", p->out, "output .bvh (canonical skeleton, 30 fps)")->required();
  app.add_option("--fill", p->fill,
                 "FROM-TO: regenerate this span so it joins the frames on both sides; seconds (2.5-4), or frames with "
                 "an f (75f-120f, at the output's 30 fps); repeatable")
      ->take_all();
  app.add_option("--extend", p->extend, "Continue the clip this many seconds past its end");
  app.add_option("--parts", p->parts,
                 "Regenerate only these body parts (comma list: root, head, spine, left_arm, right_arm, left_leg, "
                 "right_leg, left_hand, right_hand), inside the --fill spans or, without --fill, over the whole clip");
  app.add_option("--missing-parts", p->missing, "auto: generate the parts the source did not capture");
  app.add_option("--audio", p->audio, "Speech for the generated frames, aligned to the clip (t = 0 at its first frame)");
  app.add_option("--up", p->up, "a BVH input's up axis: y or z (.npz/.npy find theirs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"y", "z"}));
  motus::cli::StyleArgs& s = p->style;
  motus::cli::add_sampler_options(app, s, "Sampler steps, 1..1000; default: the model's offline steps",
                                  "Classifier-free guidance weight, 0..20 (default: the model's with --audio, 1 without)");
  app.add_option("--smooth", s.smooth,
                 "Zero-phase low-pass on the generated frames, cutoff in Hz (0 = off); default: the model's");
  return [p]() { return run_complete(*p); };
});

}  // namespace
