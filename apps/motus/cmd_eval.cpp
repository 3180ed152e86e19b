// `motus eval --audio WAV --reference R --reference-format zeggs9|bvh|beat2 --json OUT`:
// generates motion for the speech through the one offline path (runtime/stream/render_offline.h:
// exactly what `motus render --out-bvh` writes, with the same options and defaults), then scores
// it and the baselines (mean pose, random clip, nearest neighbour) with the Python evaluation
// module (training/motus_train/eval.py) run as a subprocess from the repo's .venv: the metrics
// need the FGD autoencoder and the training corpus, which live on the training side. A missing
// .venv is reported as one line, exit 3.
#include "checks.h"
#include "progress.h"
#include "cli.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/representation.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/features_npy.h"
#include "runtime/stream/render_offline.h"
#include "runtime/stream/scheduler_model.h"
#include "stream_cli.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Params {
  std::string audio, reference, format, json, corpus, out_bvh;
  motus::cli::StyleArgs style;
};

// The repo root: $MOTUS_SOURCE_DIR, else the first parent of the executable (or of the current
// directory) that holds training/motus_train/eval.py.
fs::path repo_root() {
  if (const char* env = std::getenv("MOTUS_SOURCE_DIR")) return fs::path(env);
  std::error_code ec;
  for (fs::path start : {fs::read_symlink("/proc/self/exe", ec).parent_path(), fs::current_path()}) {
    for (fs::path p = start; !p.empty(); p = p.parent_path()) {
      if (fs::exists(p / "training" / "motus_train" / "eval.py")) return p;
      if (p == p.root_path()) break;
    }
  }
  throw motus::RuntimeError("motus eval: cannot find the repository (training/motus_train/eval.py); set MOTUS_SOURCE_DIR");
}

int run_python(const fs::path& python, const fs::path& root, const std::vector<std::string>& args) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(python.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) throw motus::RuntimeError("motus eval: fork failed");
  if (pid == 0) {
    const std::string training = (root / "training").string();
    setenv("PYTHONPATH", training.c_str(), 1);
    // The child runs in training/: a relative MOTUS_BUILD (where the bindings are) must stay
    // relative to the caller's directory.
    if (const char* build = std::getenv("MOTUS_BUILD"); build && *build && fs::path(build).is_relative()) {
      std::error_code ec;
      const std::string abs_build = fs::absolute(build, ec).string();
      if (!ec) setenv("MOTUS_BUILD", abs_build.c_str(), 1);
    }
    if (chdir(training.c_str()) != 0) _exit(127);
    execv(python.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status)) return motus::cli::kRuntime;
  const int rc = WEXITSTATUS(status);
  if (rc == 127) throw motus::RuntimeError(python.string() + ": cannot run the Python evaluation");
  return rc;
}

int run(Params p) {
  for (const std::string* f : {&p.audio, &p.reference})
    if (!fs::exists(*f)) throw motus::InputError(*f, "no such file");
  motus::cli::check_output_file(p.json, "--json");
  motus::cli::check_output_file(p.out_bvh, "--out-bvh");
  const fs::path root = repo_root();
  const char* py_env = std::getenv("MOTUS_PYTHON");
  const fs::path python = py_env ? fs::path(py_env) : root / ".venv" / "bin" / "python";
  if (!fs::exists(python))
    throw motus::RuntimeError(python.string() + ": no Python venv for the metrics (run `make test` or scripts/setup, or set MOTUS_PYTHON)");

  motus::PipelineOptions o;
  auto model = motus::cli::configure_pipeline(o, p.style, motus::PipelineMode::kOffline);
  const auto& cfg = model->config();
  o.emotion = motus::resolve_style_name(cfg.emotions, p.style.emotion, "--emotion");
  o.identity = motus::resolve_style_name(cfg.identities, p.style.identity, "--identity");
  // The same reader and resampler as `motus render` (the poses do not depend on the chunking).
  std::vector<float> pcm;
  {
    auto source = motus::open_audio_file(p.audio, motus::kAudioRate);
    motus::AudioChunk chunk;
    while (source->read(chunk)) pcm.insert(pcm.end(), chunk.samples.begin(), chunk.samples.end());
  }
  motus::PipelineStats st;
  motus::MotionClip clip;
  {
    motus::cli::ProgressLine progress("eval: model", static_cast<double>(pcm.size()) / motus::kAudioRate, "s");
    clip = motus::render_offline(model, pcm.data(), pcm.size(), o, &st, [&](double s) { progress.update(s); });
  }
  if (clip.frames() < 2) throw motus::InputError(p.audio, "too short to evaluate");
  if (!p.out_bvh.empty()) motus::write_bvh(clip, p.out_bvh);

  const fs::path tmp = fs::temp_directory_path() / ("motus_eval_" + std::to_string(getpid()) + ".npy");
  {
    const std::vector<float> rep = motus::encode(clip);
    motus::NpyRowWriter npy(tmp.string(), cfg.rep_dim);
    npy.write_rows(rep.data(), clip.frames());
    npy.close();
  }
  auto abs = [](const std::string& s) { return fs::absolute(s).string(); };
  char guidance[32];
  std::snprintf(guidance, sizeof guidance, "%g", st.guidance);  // what the Pipeline resolved
  const std::string uncond = motus::uncond_name(o.sampler.uncond == motus::Uncond::Model ? cfg.uncond : o.sampler.uncond);
  std::vector<std::string> args = {"-m", "motus_train.eval", "--model", abs(o.model_path), "--audio", abs(p.audio),
                                   "--reference", abs(p.reference), "--reference-format", p.format,
                                   "--json", abs(p.json), "--generated", tmp.string(), "--steps",
                                   std::to_string(st.sampler_steps), "--guidance", guidance, "--sampler",
                                   motus::sampler_name(o.sampler.kind), "--emotion", cfg.emotions.at(o.emotion), "--identity",
                                   cfg.identities.at(o.identity), "--seed", std::to_string(o.seed),
                                   "--uncond", uncond,
                                   // Already smoothed (and its lag taken out) by the pipeline, as
                                   // render publishes it: the scorer must not filter it again.
                                   "--smooth", "0", "--generated-smooth", std::to_string(st.smooth_hz)};
  if (!p.corpus.empty()) args.insert(args.end(), {"--corpus", abs(p.corpus)});
  std::printf("eval: %d frames from the offline pipeline (%lld windows, %s %d steps, guidance %s, smoothing %s)\n",
              clip.frames(), static_cast<long long>(st.windows), motus::sampler_name(o.sampler.kind), st.sampler_steps, guidance,
              motus::cli::smoothing_label(st).c_str());
  const int rc = run_python(python, root, args);
  std::error_code ec;
  fs::remove(tmp, ec);
  return rc == 0 ? motus::cli::kOk : (rc == 1 ? motus::cli::kBadInput : motus::cli::kRuntime);
}

motus::cli::Command eval_cmd("eval", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Generate motion for a speech file with the engine and score it and the baselines "
                  "(mean pose, random clip, nearest neighbour) against a reference: FGD, BeatAlign, diversity");
  app.add_option("--audio", p->audio, "Speech (WAV/FLAC/...)")->required();
  app.add_option("--reference", p->reference, "Ground-truth motion for the speech")->required();
  app.add_option("--reference-format", p->format, "zeggs9 (.npy), bvh, or beat2 (.npz)")
      ->required()
      ->check(CLI::IsMember({"zeggs9", "bvh", "beat2"}));
  app.add_option("--json", p->json, "Output JSON: model, mean_pose, random_clip, nearest_neighbour")->required();
  app.add_option("--out-bvh", p->out_bvh, "Also write the scored motion as BVH (what `motus render --out-bvh` writes)");
  // The model, sampler, style, root and smoothing options of `motus render`, with its defaults.
  motus::cli::add_style_options(app, p->style);
  app.add_option("--corpus", p->corpus,
                 "Corpus cache for the baselines (default training/runs/cache3; built from ../shared/data's "
                 "paired takes when missing)");
  return [p]() { return run(*p); };
});

}  // namespace
