// `motus batch MANIFEST --out DIR`: renders every clip a manifest lists (apps/batch/manifest.h),
// loading the model once and spreading the items over worker threads (one per core by default,
// one model thread each: short clips keep every core busy that way). A bad item is listed in
// DIR/failures.jsonl and the batch goes on; a re-run skips the items whose outputs exist.
// Exit 0 when every item was rendered or already done, 1 when any failed.
#include <cstdio>
#include <filesystem>
#include <thread>

#include <spdlog/spdlog.h>

#include "apps/batch/batch_run.h"
#include "checks.h"
#include "cli.h"
#include "model_path.h"
#include "progress.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/render/video.h"
#include "stream_cli.h"

namespace {

struct BatchArgs {
  std::string manifest, out, outputs = "bvh", size = "1280x720", avatar;
  int workers = 0;
  motus::cli::StyleArgs style;
};

motus::batch::RenderSettings defaults_from(const motus::cli::StyleArgs& a) {
  motus::batch::RenderSettings s;
  if (a.steps != -1) s.steps = a.steps;
  if (a.guidance != -1) s.guidance = a.guidance;
  if (!(a.smooth < 0)) s.smooth_hz = a.smooth;
  s.emotion = a.emotion;
  s.identity = a.identity;
  s.seed = a.seed;
  s.root = a.root;
  s.sampler = a.sampler;
  s.uncond = a.uncond;
  s.threads = a.threads > 0 ? a.threads : 1;
  // Retrieval as render takes it: the flags, else the model's default, from --library, else
  // $MOTUS_LIBRARY or the shipped library (needed only when retrieval is asked for).
  s.retrieval = a.retrieval;
  if (a.retrieval_strength != -1) s.retrieval_strength = a.retrieval_strength;
  s.library = motus::cli::resolve_library_path(a.library, !a.retrieval.empty() && a.retrieval != "off");
  return s;
}

int run_batch_cmd(const BatchArgs& a) {
  using namespace motus;
  namespace fs = std::filesystem;
  cli::check_input_file(a.manifest, "manifest");
  cli::check_output_dir(a.out, "--out");
  cli::check_int_range(a.workers, 0, 1024, "--workers");
  cli::check_style_args(a.style);
  batch::BatchOptions o;
  o.out_dir = a.out;
  o.outputs = batch::parse_outputs(a.outputs, "--outputs");
  o.defaults = defaults_from(a.style);
  o.avatar = a.avatar;
  if (!a.avatar.empty()) cli::check_input_file(a.avatar, "--avatar");
  render::parse_size(a.size, o.width, o.height, "--size");
  const std::vector<batch::BatchItem> items = batch::read_manifest(a.manifest);
  std::shared_ptr<const Model> model(Model::load(cli::resolve_model_path(a.style.model)));
  batch::check_settings(*model, o.defaults);  // a bad --emotion fails here, not once per item
  fs::create_directories(a.out);
  const int workers = a.workers > 0 ? a.workers : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  spdlog::info("batch: {} items from {}, {} workers x {} model threads", items.size(), a.manifest, workers, o.defaults.threads);
  batch::BatchSummary sum;
  {
    cli::ProgressLine progress("batch", static_cast<double>(items.size()), "items");
    sum = batch::run_batch(model, items, o, workers, [&](const batch::ItemResult& r, int done) {
      if (r.status == batch::ItemResult::kFailed) spdlog::warn("batch: {}: {}", r.id.empty() ? r.audio : r.id, r.error);
      progress.update(done);
    });
  }
  const double per_min = sum.seconds > 0 ? 60.0 * sum.rendered / sum.seconds : 0.0;
  std::printf("batch: %zu items: %d rendered, %d already done, %d failed in %.1f s (%.1f clips/min, %.0f s of speech)\n",
              items.size(), sum.rendered, sum.skipped, sum.failed, sum.seconds, per_min, sum.audio_seconds);
  if (sum.failed > 0) {
    std::printf("batch: failures listed in %s\n", (fs::path(a.out) / "failures.jsonl").c_str());
    return cli::kBadInput;
  }
  return cli::kOk;
}

motus::cli::Command batch_cmd("batch", [](CLI::App& app) {
  auto a = std::make_shared<BatchArgs>();
  app.description("Render every clip of a manifest (CSV or JSON Lines of audio paths) with one model load");
  app.add_option("manifest", a->manifest, "CSV (header: audio,id,emotion,identity,seed,steps,guidance,smooth,outputs,avatar) "
                                          "or JSONL with the same keys; relative paths from the manifest's folder")
      ->required();
  app.add_option("--out", a->out, "Output folder (created): ID.bvh / ID.npz / ID.mp4, failures.jsonl")->required();
  app.add_option("--outputs", a->outputs, "Outputs for items that name none: bvh, npz, mp4 (comma list)")->capture_default_str();
  app.add_option("--workers", a->workers, "Items rendered at once (0 = one per core)")->capture_default_str();
  app.add_option("--avatar", a->avatar, "Avatar (.vrm/.glb) for mp4 outputs (default: the built-in one)");
  app.add_option("--size", a->size, "mp4 frame size WxH")->capture_default_str();
  motus::cli::add_style_options(app, a->style);
  app.get_option("--threads")->description("Model threads per worker (0 = 1)");
  return [a]() { return run_batch_cmd(*a); };
});

}  // namespace
