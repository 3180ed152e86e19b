// `motus eval --model M --audio WAV --reference R --reference-format zeggs9|bvh|beat2 --json OUT`:
// generates motion for the speech with the C++ engine (the same Generator the live path runs),
// then scores it and the baselines (mean pose, random clip, nearest neighbour) with the Python
// evaluation module (training/motus_train/eval.py) run as a subprocess from the repo's .venv:
// the metrics need the FGD autoencoder, librosa onsets and the training corpus, which live on
// the training side. A missing .venv is reported as one line, exit 3.
#include "checks.h"
#include "cli.h"
#include "runtime/error.h"
#include "runtime/model/generator.h"
#include "runtime/model/model.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"
#include "runtime/stream/features_npy.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/thread_pool.h"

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
  std::string model, audio, reference, format, json, emotion = "neutral", identity, corpus;
  std::string sampler = "ddim", uncond;
  int steps = 25, threads = 2, overlap = 30;
  float guidance = -1.0f;  // < 0: the model's default
  double smooth = -1.0;    // < 0: the model's default
  uint64_t seed = 0;
};

int index_of(const std::vector<std::string>& names, const std::string& name, const std::string& what) {
  auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) {
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    throw motus::InputError(what, "unknown name '" + name + "' (model has: " + all + ")");
  }
  return static_cast<int>(it - names.begin());
}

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

// Window starts covering `total` frames with `window`-frame windows overlapping by `overlap`.
std::vector<int> plan(int total, int window, int overlap) {
  if (total <= window) return {0};
  std::vector<int> s;
  for (int v = 0; v + window <= total; v += window - overlap) s.push_back(v);
  if (s.back() + window < total) s.push_back(total - window);
  return s;
}

// Linear cross-fade, the same weights as motus_train.eval.crossfade.
std::vector<float> crossfade(const std::vector<std::vector<float>>& wins, const std::vector<int>& starts, int n,
                             int total, int dim, int overlap) {
  std::vector<double> acc(static_cast<size_t>(total) * dim, 0.0), wsum(total, 0.0);
  for (size_t w = 0; w < wins.size(); ++w) {
    const int s = starts[w], k = std::min(overlap, n);
    for (int i = 0; i < n; ++i) {
      double r = 1.0;
      if (s > 0 && i < k) r = (i + 1.0) / (k + 1.0);
      if (s + n < total && i >= n - k) r = std::min(r, (k - (i - (n - k))) / (k + 1.0));
      for (int c = 0; c < dim; ++c) acc[static_cast<size_t>(s + i) * dim + c] += r * wins[w][static_cast<size_t>(i) * dim + c];
      wsum[s + i] += r;
    }
  }
  std::vector<float> out(acc.size());
  for (int t = 0; t < total; ++t)
    for (int c = 0; c < dim; ++c)
      out[static_cast<size_t>(t) * dim + c] = static_cast<float>(acc[static_cast<size_t>(t) * dim + c] / std::max(wsum[t], 1e-9));
  return out;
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
  for (const std::string* f : {&p.model, &p.audio, &p.reference})
    if (!fs::exists(*f)) throw motus::InputError(*f, "no such file");
  motus::cli::check_output_file(p.json, "--json");
  if (p.guidance != -1.0f) motus::cli::check_range(p.guidance, 0, 20, "--guidance");
  const fs::path root = repo_root();
  const char* py_env = std::getenv("MOTUS_PYTHON");
  const fs::path python = py_env ? fs::path(py_env) : root / ".venv" / "bin" / "python";
  if (!fs::exists(python))
    throw motus::RuntimeError(python.string() + ": no Python venv for the metrics (run `make test` or scripts/setup, or set MOTUS_PYTHON)");

  if (!(p.smooth < 0)) motus::check_smooth_cutoff(p.smooth, motus::kFeatureFps, "--smooth");
  auto model = motus::Model::load(p.model);
  const auto& cfg = model->config();
  const int emotion = index_of(cfg.emotions, p.emotion, "--emotion");
  const int identity = p.identity.empty() ? 0 : index_of(cfg.identities, p.identity, "--identity");
  const std::vector<float> audio = motus::load_audio_16k(p.audio);
  const std::vector<float> feats = motus::extract_features(audio.data(), audio.size());
  const int total = static_cast<int>(feats.size() / motus::kFeatureDim);
  if (total < 2) throw motus::InputError(p.audio, "too short to evaluate");

  const int window = std::min(cfg.max_frames, total);
  const std::vector<int> starts = plan(total, window, p.overlap);
  std::vector<motus::WindowRequest> reqs(starts.size());
  for (size_t i = 0; i < starts.size(); ++i) {
    reqs[i].features = feats.data() + static_cast<size_t>(starts[i]) * motus::kFeatureDim;
    reqs[i].frames = window;
    reqs[i].emotion = emotion;
    reqs[i].identity = identity;
    reqs[i].seed = p.seed + i;
  }
  motus::ThreadPool pool(p.threads);
  motus::GeneratorOptions go;
  go.max_batch = static_cast<int>(reqs.size());
  go.max_frames = window;
  motus::Generator gen(*model, pool, go);
  motus::SamplerSettings ss;
  ss.kind = p.sampler;
  ss.steps = p.steps;
  ss.guidance = p.guidance < 0 ? cfg.guidance : p.guidance;
  ss.uncond = p.uncond;
  const auto wins = gen.generate(reqs, ss);
  const std::vector<float> motion = crossfade(wins, starts, window, total, cfg.rep_dim, p.overlap);

  const fs::path tmp = fs::temp_directory_path() / ("motus_eval_" + std::to_string(getpid()) + ".npy");
  {
    motus::NpyRowWriter npy(tmp.string(), cfg.rep_dim);
    npy.write_rows(motion.data(), total);
    npy.close();
  }
  auto abs = [](const std::string& s) { return fs::absolute(s).string(); };
  char guidance[32];
  std::snprintf(guidance, sizeof guidance, "%g", ss.guidance);
  std::vector<std::string> args = {"-m", "motus_train.eval", "--model", abs(p.model), "--audio", abs(p.audio),
                                   "--reference", abs(p.reference), "--reference-format", p.format,
                                   "--json", abs(p.json), "--generated", tmp.string(), "--steps",
                                   std::to_string(p.steps), "--guidance", guidance, "--sampler", p.sampler,
                                   "--emotion", p.emotion, "--seed", std::to_string(p.seed)};
  if (!p.identity.empty()) args.insert(args.end(), {"--identity", p.identity});
  if (!p.corpus.empty()) args.insert(args.end(), {"--corpus", abs(p.corpus)});
  args.insert(args.end(), {"--uncond", p.uncond.empty() ? cfg.uncond : p.uncond});
  // The runtime's output low-pass, applied on the Python side through the binding (the same
  // PoseSmoother the Pipeline runs), so the scores are of what render and live publish.
  const double smooth = p.smooth < 0 ? cfg.smooth_hz : p.smooth;
  char smooth_s[32];
  std::snprintf(smooth_s, sizeof smooth_s, "%g", smooth);
  args.insert(args.end(), {"--smooth", smooth_s});
  std::printf("eval: %d frames generated by the engine (%zu windows, %s %d steps, guidance %s, smoothing %s Hz)\n",
              total, starts.size(), p.sampler.c_str(), p.steps, guidance, smooth_s);
  const int rc = run_python(python, root, args);
  std::error_code ec;
  fs::remove(tmp, ec);
  return rc == 0 ? motus::cli::kOk : (rc == 1 ? motus::cli::kBadInput : motus::cli::kRuntime);
}

motus::cli::Command eval_cmd("eval", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Generate motion for a speech file with the engine and score it and the baselines "
                  "(mean pose, random clip, nearest neighbour) against a reference: FGD, BeatAlign, diversity");
  app.add_option("--model", p->model, "Model weights (.safetensors)")->required();
  app.add_option("--audio", p->audio, "Speech (WAV/FLAC/...)")->required();
  app.add_option("--reference", p->reference, "Ground-truth motion for the speech")->required();
  app.add_option("--reference-format", p->format, "zeggs9 (.npy), bvh, or beat2 (.npz)")
      ->required()
      ->check(CLI::IsMember({"zeggs9", "bvh", "beat2"}));
  app.add_option("--json", p->json, "Output JSON: model, mean_pose, random_clip, nearest_neighbour")->required();
  app.add_option("--steps", p->steps, "Sampler steps")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--sampler", p->sampler, "ddim or ddpm")->capture_default_str()->check(CLI::IsMember({"ddim", "ddpm"}));
  app.add_option("--guidance", p->guidance, "Guidance weight (default: the model's)");
  app.add_option("--uncond", p->uncond, "Guidance's unconditional pass: style or speech (default: the model's)")
      ->check(CLI::IsMember({"style", "speech"}));
  app.add_option("--smooth", p->smooth, "Output low-pass cutoff in Hz, as render/live apply it (default: the model's; 0 = off)");
  app.add_option("--emotion", p->emotion, "Emotion name")->capture_default_str();
  app.add_option("--identity", p->identity, "Identity name (default: the model's first)");
  app.add_option("--seed", p->seed, "Noise seed")->capture_default_str();
  app.add_option("--corpus", p->corpus,
                 "Corpus cache for the baselines (default training/runs/cache3; built from ../shared/data's "
                 "paired takes when missing)");
  app.add_option("--threads", p->threads, "Engine threads")->capture_default_str()->check(CLI::Range(1, 256));
  return [p]() { return run(*p); };
});

}  // namespace
