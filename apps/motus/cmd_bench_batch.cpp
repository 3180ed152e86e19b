// `motus bench batch`: clips per minute when rendering many short clips, side by side on this
// machine: the CLI once per clip (the model loaded every time: the baseline), one process
// rendering one clip at a time with every core, `motus batch` (one worker per core, one model
// thread each), and a local Ray cluster through motus.ray (one actor per core). Every figure is
// also given as a ratio against the baseline.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <sndfile.h>

#include "apps/batch/batch_run.h"
#include "checks.h"
#include "cli.h"
#include "model_path.h"
#include "runtime/error.h"
#include "runtime/model/cpu_features.h"
#include "runtime/model/model.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"

namespace fs = std::filesystem;

namespace {

struct Params {
  std::string audio = std::string(MOTUS_SOURCE_DIR) + "/assets/samples/beat2_scott_excerpt.wav";
  std::string model;
  int clips = 12;
  double seconds = 3.0;
  bool ray = true;
  std::string json;
};

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Cuts `n` clips of `seconds` from the speech (wrapping around) into `dir` as 16 kHz WAVs.
std::vector<std::string> cut_clips(const std::string& audio, int n, double seconds, const fs::path& dir) {
  const std::vector<float> pcm = motus::load_audio_16k(audio);
  const size_t len = static_cast<size_t>(seconds * motus::kAudioRate);
  if (pcm.size() < len) throw motus::InputError(audio, "shorter than --seconds");
  std::vector<std::string> paths;
  for (int i = 0; i < n; ++i) {
    const size_t start = (static_cast<size_t>(i) * len) % std::max<size_t>(1, pcm.size() - len);
    const std::string p = (dir / ("clip" + std::to_string(i) + ".wav")).string();
    SF_INFO info{};
    info.samplerate = motus::kAudioRate;
    info.channels = 1;
    info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    SNDFILE* f = sf_open(p.c_str(), SFM_WRITE, &info);
    if (!f) throw motus::RuntimeError(p + ": cannot write");
    sf_write_float(f, pcm.data() + start, static_cast<sf_count_t>(len));
    sf_close(f);
    paths.push_back(p);
  }
  return paths;
}

int run(const Params& p) {
  using namespace motus;
  cli::check_input_file(p.audio, "--audio");
  cli::check_int_range(p.clips, 1, 10000, "--clips");
  cli::check_range(p.seconds, 0.5, 600, "--seconds");
  const std::string model_path = cli::resolve_model_path(p.model);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const fs::path dir = fs::temp_directory_path() / ("motus_bench_batch_" + std::to_string(::getpid()));
  fs::create_directories(dir / "clips");
  const std::vector<std::string> clips = cut_clips(p.audio, p.clips, p.seconds, dir / "clips");
  std::vector<batch::BatchItem> items;
  for (size_t i = 0; i < clips.size(); ++i) {
    batch::BatchItem it;
    it.audio = clips[i];
    it.id = "clip" + std::to_string(i);
    items.push_back(it);
  }
  std::printf("bench batch: %d clips of %.1f s, %d cores (%s)\n", p.clips, p.seconds, cores, ops::cpu_isa_summary().c_str());
  nlohmann::json j{{"clips", p.clips}, {"clip_seconds", p.seconds}, {"cores", cores}, {"cpu_isa", ops::cpu_isa_summary()}};

  // Baseline: one `motus render` process per clip, as a shell loop over a corpus does.
  std::error_code ec;
  const std::string self = fs::read_symlink("/proc/self/exe", ec).string();
  auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < clips.size(); ++i) {
    const std::string cmd = "'" + self + "' --progress never render --model '" + model_path + "' --audio '" + clips[i] +
                            "' --out-bvh '" + (dir / ("cli" + std::to_string(i) + ".bvh")).string() + "' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) throw RuntimeError("bench batch: `motus render` failed on " + clips[i]);
  }
  const double cli_s = since(t0);
  const double base = 60.0 * p.clips / cli_s;
  auto report = [&](const char* what, double secs, const char* key) {
    const double per_min = 60.0 * p.clips / secs;
    std::printf("  %-44s %7.1f clips/min  %5.2fx\n", what, per_min, per_min / base);
    j[key] = {{"seconds", secs}, {"clips_per_min", per_min}, {"ratio", per_min / base}};
  };
  report("motus render per clip (baseline)", cli_s, "cli_per_clip");

  std::shared_ptr<const Model> model(Model::load(model_path));
  auto batch_run = [&](int workers, int threads, const char* sub) {
    batch::BatchOptions o;
    o.out_dir = (dir / sub).string();
    o.defaults.threads = threads;
    const auto t = std::chrono::steady_clock::now();
    const batch::BatchSummary s = batch::run_batch(model, items, o, workers);
    if (s.rendered != p.clips) throw RuntimeError("bench batch: only " + std::to_string(s.rendered) + " clips rendered");
    return since(t);
  };
  report("one process, one clip at a time, all cores", batch_run(1, cores, "one"), "one_process");
  report(("motus batch, " + std::to_string(cores) + " workers x 1 thread").c_str(), batch_run(cores, 1, "batch"), "batch");

  if (p.ray) {
    const std::string py = std::string(MOTUS_SOURCE_DIR) + "/.venv/bin/python";
    const std::string script = std::string(MOTUS_SOURCE_DIR) + "/bench/batch_ray.py";
    if (!fs::exists(py)) {
      std::printf("  ray: skipped (%s missing: make setup)\n", py.c_str());
    } else {
      const std::string cmd = py + " " + script + " '" + (dir / "clips").string() + "' '" + (dir / "ray").string() +
                              "' " + std::to_string(cores) + " 2>/dev/null";
      FILE* f = popen(cmd.c_str(), "r");
      std::string out;
      char buf[4096];
      while (f && fgets(buf, sizeof buf, f)) out += buf;
      const int rc = f ? pclose(f) : -1;
      const auto brace = out.rfind('{');
      if (rc != 0 || brace == std::string::npos) throw RuntimeError("bench batch: the Ray run failed (" + cmd + ")");
      const auto r = nlohmann::json::parse(out.substr(brace));
      report(("local Ray cluster, " + std::to_string(cores) + " actors").c_str(), r["seconds"].get<double>(), "ray");
      j["ray"]["startup_s"] = r["startup_s"];
      std::printf("  (Ray cluster start-up, not counted above: %.1f s)\n", r["startup_s"].get<double>());
    }
  }
  fs::remove_all(dir, ec);
  if (!p.json.empty()) std::ofstream(p.json) << j.dump(2) << "\n";
  return 0;
}

motus::cli::BenchSubject bench_batch("batch", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Clips per minute: the CLI per clip vs one process vs `motus batch` vs a local Ray cluster");
  app.add_option("--audio", p->audio, "Speech the clips are cut from")->capture_default_str();
  app.add_option("--clips", p->clips, "Number of clips")->capture_default_str();
  app.add_option("--seconds", p->seconds, "Length of each clip, seconds")->capture_default_str();
  app.add_option("--model", p->model, "Model weights (default: the shipped model)");
  app.add_flag("!--no-ray", p->ray, "Leave out the Ray cluster");
  app.add_option("--json", p->json, "Also write the figures as JSON");
  return [p]() { return run(*p); };
});

}  // namespace
