// `motus eval --audio WAV --reference R --reference-format zeggs9|bvh|beat2 --json OUT`:
// generates motion for the speech through the one offline path (runtime/stream/render_offline.h:
// exactly what `motus render --out-bvh` writes, with the same options and defaults) or, with
// --live, through the live pipeline with the speech replayed at wall-clock speed (what `motus
// live --audio F --realtime` publishes, its latency and misses under "live"), then scores
// it and the baselines (mean pose, random clip, nearest neighbour) with the Python evaluation
// module (training/motus_train/eval.py) run as a subprocess from the repo's .venv: the metrics
// need the FGD autoencoder and the training corpus, which live on the training side. A missing
// .venv is reported as one line, exit 3.
// The runtime then adds its own GENEA proxies (runtime/retrieval/genea_metrics.h) under "genea":
// for the model's motion (the same numbers as the Python "model" figures, computed in C++), and
// for random-clip and speech nearest-neighbour baselines retrieved from the motion library
// (--library, default the shipped one), the reference's take and --exclude takes left out.
#include <cmath>

#include "checks.h"
#include "model_path.h"
#include "progress.h"
#include "cli.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/clip_resample.h"
#include "runtime/retrieval/baselines.h"
#include "runtime/retrieval/genea_metrics.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/motion_descriptor.h"
#include "runtime/motion/representation.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/features_npy.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/render_offline.h"
#include "runtime/stream/scheduler_model.h"
#include "stats_json.h"
#include "stream_cli.h"

#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Params {
  std::string audio, reference, format, json, corpus, out_bvh;
  std::vector<std::string> exclude;
  bool live = false;
  motus::cli::StyleArgs style;
};

// The live path on a file: the speech fed at wall-clock speed from this thread into a live
// Pipeline (as `motus live --audio F --realtime` feeds it from its capture thread), the published
// poses kept. Takes as long as the speech.
motus::MotionClip live_motion(const std::shared_ptr<const motus::Model>& model, const motus::PipelineOptions& o,
                              const std::string& audio, double seconds, motus::PipelineStats& st) {
  motus::Pipeline p(model, o);
  motus::cli::ClipSink clip;
  p.add_sink(&clip);
  p.start();
  auto source = motus::make_paced(motus::open_audio_file(audio, 320));
  {
    motus::cli::ProgressLine progress("eval: live", seconds, "s", 0.0);
    motus::AudioChunk c;
    double fed = 0;
    while (source->read(c)) {
      p.feed_audio(c.samples.data(), c.samples.size(), motus::kAudioRate, c.capture_time);
      fed += static_cast<double>(c.samples.size()) / motus::kAudioRate;
      progress.update(fed);
    }
    progress.finish();
  }
  p.finish();
  if (const std::string e = p.error(); !e.empty()) throw motus::RuntimeError("the live stream stopped: " + e);
  st = p.stats();
  return clip.clip;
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

nlohmann::json proxies_json(const std::vector<float>& rep, int n, const std::vector<float>& ref_pos) {
  const std::vector<float> pos = motus::eval_positions(rep.data(), n);
  const motus::GeneaProxies g = motus::genea_proxies({pos.data(), n, motus::kEvalJoints}, {ref_pos.data(), n, motus::kEvalJoints});
  return {{"acc_ratio", g.acc_ratio}, {"jerk_ratio", g.jerk_ratio}, {"speed_hellinger", g.speed_hellinger},
          {"speed_follow", g.speed_follow}};
}

// The "genea" block: the model's motion and the library baselines against the reference, cut to
// the frames the Python scorer uses (speech features, reference and motion, the shortest).
nlohmann::json genea_block(const Params& p, const motus::Library& lib, const motus::BaselineScope& scope,
                           const std::string& identity, const std::vector<float>& gen_rep, int gen_frames,
                           const std::vector<float>& feats, uint64_t seed) {
  const motus::MotionClip ref_clip = motus::resample_clip(motus::read_motion_file(p.reference), motus::kFeatureFps);
  const std::vector<float> ref_rep = motus::encode(ref_clip);
  const int n = std::min({gen_frames, ref_clip.frames(), static_cast<int>(feats.size() / motus::kFeatureDim)});
  const std::vector<float> ref_pos = motus::eval_positions(ref_rep.data(), n);
  const motus::JointPositions ref{ref_pos.data(), n, motus::kEvalJoints};
  nlohmann::json j = {{"computed_by", "motus runtime (runtime/retrieval/genea_metrics.h)"}, {"frames", n},
                      {"model", proxies_json(gen_rep, n, ref_pos)},
                      {"reference", {{"mean_acceleration", motus::mean_acceleration(ref)}, {"mean_jerk", motus::mean_jerk(ref)}}}};
  std::vector<std::string> left_out;
  for (int t : scope.exclude) left_out.push_back(lib.takes()[t].name);
  std::sort(left_out.begin(), left_out.end());
  left_out.erase(std::unique(left_out.begin(), left_out.end()), left_out.end());
  j["library"] = {{"path", lib.path()}, {"speaker", scope.speaker}, {"excluded", left_out}};
  if (scope.speaker.empty()) {  // another speaker's capture is no baseline for this one
    j["random_clip"] = j["nearest_neighbour"] = nullptr;
    j["library"]["note"] = "no take of speaker '" + identity + "' in " + lib.path() +
                           " (build one that has it: motus library build --data DIR --out F, then --library F)";
    return j;
  }
  j["random_clip"] = proxies_json(motus::random_clip_baseline(lib, n, scope, seed), n, ref_pos);
  try {
    j["nearest_neighbour"] = proxies_json(motus::speech_nearest_neighbour(lib, feats.data(), n, scope), n, ref_pos);
  } catch (const motus::InputError& e) {  // a speaker whose library part is motion only
    j["nearest_neighbour"] = nullptr;
    j["library"]["note"] = e.what();
  }
  return j;
}

// The baselines' scope: the model's speaker (left empty when the library has none of it), without
// --exclude's takes and the reference's own take and its mirror (a perfect match that would
// flatter retrieval): by the reference's name, and by the speech's content (take_with_speech).
motus::BaselineScope baseline_scope(const Params& p, const motus::Library& lib, const std::string& identity,
                                    const std::vector<float>& feats) {
  motus::BaselineScope scope;
  const auto speakers = lib.speakers();
  if (std::find(speakers.begin(), speakers.end(), identity) != speakers.end()) scope.speaker = identity;
  for (const std::string& x : p.exclude) {
    const auto t = lib.takes_named(x);
    if (t.empty()) throw motus::InputError("--exclude " + x, "no take of that name in " + lib.path());
    scope.exclude.insert(scope.exclude.end(), t.begin(), t.end());
  }
  std::vector<int> own = lib.takes_named(fs::path(p.reference).stem().string());
  if (const int t = lib.take_with_speech(feats.data(), static_cast<int>(feats.size() / motus::kFeatureDim), scope.speaker);
      t >= 0) {
    if (std::find(own.begin(), own.end(), t) == own.end())
      spdlog::info("eval: {} is the speech of library take {} (matched by content): it and its mirror are left out "
                   "of the retrieval and the baselines", p.audio, lib.takes()[t].name);
    own.push_back(t);
  }
  for (int t : own)
    for (int u : lib.takes_named(lib.takes()[t].group)) scope.exclude.push_back(u);
  return scope;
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
  auto model = motus::cli::configure_pipeline(o, p.style, p.live ? motus::PipelineMode::kLive : motus::PipelineMode::kOffline);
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
  const std::vector<float> feats = motus::extract_features(pcm.data(), pcm.size());
  // The copy the pipeline's retrieval loaded, when it did (one load of a large library, not two).
  const std::shared_ptr<const motus::Library> library =
      motus::Library::load_shared(motus::cli::resolve_library_path(p.style.library));
  const motus::BaselineScope scope = baseline_scope(p, *library, cfg.identities.at(o.identity), feats);
  if (o.exemplars) {  // retrieval leaves out what the baselines do: the reference's take above all
    auto ret = std::make_shared<motus::ExemplarRetriever>(library, cfg, scope.exclude);
    ret->check_identity(o.identity);
    o.exemplars = std::move(ret);
  }
  motus::PipelineStats st;
  motus::MotionClip clip;
  const double seconds = static_cast<double>(pcm.size()) / motus::kAudioRate;
  if (p.live) {
    clip = live_motion(model, o, p.audio, seconds, st);
  } else {
    motus::cli::ProgressLine progress("eval: model", seconds, "s");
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
  const fs::path live_stats = fs::temp_directory_path() / ("motus_eval_" + std::to_string(getpid()) + "_live.json");
  if (p.live) {
    motus::cli::write_stats_json(st, live_stats.string());
    args.insert(args.end(), {"--generated-live", live_stats.string()});
  }
  std::printf("eval: %d frames from the %s pipeline (%lld windows, %s %d steps, guidance %s, smoothing %s)\n",
              clip.frames(), p.live ? "live" : "offline", static_cast<long long>(st.windows),
              motus::sampler_name(o.sampler.kind), st.sampler_steps, guidance, motus::cli::smoothing_label(st).c_str());
  if (p.live)
    std::printf("eval: live latency p50 %.0f / p95 %.0f / max %.0f ms, %lld deadline misses\n", st.latency.p50_ms,
                st.latency.p95_ms, st.latency.max_ms, static_cast<long long>(st.deadline_misses));
  if (p.live && st.deadline_misses > 0)
    spdlog::warn("eval: {} live windows missed their deadline: those frames are held poses, not the model's motion "
                 "(the machine could not keep real time; score on a quieter one)", st.deadline_misses);
  const int rc = run_python(python, root, args);
  std::error_code ec;
  fs::remove(tmp, ec);
  fs::remove(live_stats, ec);
  if (rc == 0) {
    // Appended to the Python JSON as text: every byte it wrote stays as it is (its NaN, its
    // number formatting, its key order).
    std::string text;
    {
      std::ifstream in(p.json, std::ios::binary);
      text.assign(std::istreambuf_iterator<char>(in), {});
    }
    const size_t close = text.find_last_of('}');
    if (close == std::string::npos) throw motus::RuntimeError(p.json + ": the Python evaluation wrote no JSON object");
    const std::vector<float> rep = motus::encode(clip);
    nlohmann::json j;
    j["genea"] = genea_block(p, *library, scope, cfg.identities.at(o.identity), rep, clip.frames(), feats, o.seed);
    if (st.retrieval != "off")  // absent when off: the JSON of a run without retrieval stays as it was
      j["genea"]["retrieval"] = {{"mode", st.retrieval}, {"strength", st.retrieval_strength},
                                 {"windows", st.retrieval_windows}, {"cpu_ms_per_window", st.retrieval_cpu_ms_per_window}};
    std::string block = j["genea"].dump(1);
    for (size_t i = block.find('\n'); i != std::string::npos; i = block.find('\n', i + 1)) block.insert(i + 1, " ");
    text = text.substr(0, close);
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    text += ",\n \"genea\": " + block + "\n}";
    {
      std::ofstream out(p.json, std::ios::binary);
      out << text;
      if (!out) throw motus::RuntimeError(p.json + ": cannot write");
    }
    const auto& g = j["genea"];
    auto line = [&](const char* name) {
      if (g[name].is_null()) return std::printf("  genea/%-18s (none: %s)\n", name, g["library"].value("note", std::string()).c_str()), void();
      const nlohmann::json& f = g[name]["speed_follow"];  // null (NaN) under three 2-s windows
      char follow[16] = "n/a";
      if (f.is_number() && std::isfinite(f.get<double>())) std::snprintf(follow, sizeof follow, "%.3f", f.get<double>());
      std::printf("  genea/%-18s jerk ratio %.3f, acc ratio %.3f, speed Hellinger %.3f, speed follow %s\n", name,
                  g[name]["jerk_ratio"].get<double>(), g[name]["acc_ratio"].get<double>(), g[name]["speed_hellinger"].get<double>(),
                  follow);
    };
    std::printf("GENEA proxies (runtime; baselines from %s, speaker %s):\n", g["library"]["path"].get<std::string>().c_str(),
                cfg.identities.at(o.identity).c_str());
    for (const char* s : {"model", "random_clip", "nearest_neighbour"}) line(s);
  }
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
  app.add_flag("--live", p->live,
               "Score what `motus live --audio WAV --realtime` publishes instead (the live windows, steps, guidance and "
               "causal smoothing; takes as long as the speech); its latency and deadline misses go under \"live\"");
  // The model, sampler, style, root and smoothing options of `motus render`, with its defaults.
  motus::cli::add_style_options(app, p->style);
  app.add_option("--corpus", p->corpus,
                 "Corpus cache for the baselines (default training/runs/cache3; built from ../shared/data's "
                 "paired takes when missing)");
  // --library (in the style options) also gives the baselines their capture.
  app.add_option("--exclude", p->exclude, "Leave this library take (or group) out of the baselines; repeatable "
                                          "(the reference's own take always is)");
  return [p]() { return run(*p); };
});

}  // namespace
