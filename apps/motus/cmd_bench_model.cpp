// `motus bench model`: speed of the denoiser and sampler on this machine, with two baselines
// run side by side in the same command: OpenBLAS sgemm on the forward's own matrix shapes, and
// (with --compare-torch) the PyTorch twin on the same inputs and thread count.
// Offline and live are timed each as its pipeline runs them: offline at the model's render steps
// and guidance on every core; live at the live plan's window and hop (runtime/stream/window_plan.h),
// the file's live steps and guidance and the live model thread count, so the live RTF says whether
// `motus live` keeps up (a window every hop frames), not what a render-sized window would cost.
#include <cblas.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "cli.h"
#include "runtime/error.h"
#include "runtime/model/cpu_features.h"
#include "runtime/model/forward_plan.h"
#include "runtime/model/generator.h"
#include "runtime/model/graph.h"
#include "runtime/model/model.h"
#include "runtime/motion/representation.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline_options.h"
#include "runtime/stream/window_plan.h"
#include "runtime/thread_pool.h"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Params {
  std::string model = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";
  std::string audio = std::string(MOTUS_SOURCE_DIR) + "/assets/samples/beat2_scott_excerpt.wav";
  int steps = 0, frames = 300, threads = 0, repeats = 10, rounds = 5, pairs = 20;
  float guidance = -1;
  // Live: the shipped plan's window and hop, the file's live sampler, the live thread default.
  int live_frames = motus::LivePlan{}.window, live_hop = motus::LivePlan{}.hop(), live_steps = 0,
      live_threads = motus::kLiveDefaultThreads;
  float live_guidance = -1;
  std::string precision = "fp32", json_out;
  bool compare_torch = false;
};

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

using Shape = motus::MatmulShape;

// The matrix products of one guided step (batch 2B) of the forward, as the graph issues them
// (runtime/model/forward_plan.h).
std::vector<Shape> forward_shapes(const motus::ModelConfig& c, int B2, int T) { return motus::plan_forward(c, B2, T).matmuls; }

// OpenBLAS on those shapes with every worker running its own full sgemm at once: the rate the
// library itself reaches on this machine and thread count, the ceiling the engine is held to.
double blas_gflops(motus::ThreadPool& pool, const std::vector<Shape>& shapes) {
  double flop = 0, sec = 0;
  for (const Shape& sh : shapes) {
    std::vector<std::vector<float>> A(pool.size()), W(pool.size()), C(pool.size());
    for (int w = 0; w < pool.size(); ++w) {
      A[w].assign(static_cast<size_t>(sh.M) * sh.K, 0.5f);
      W[w].assign(static_cast<size_t>(sh.N) * sh.K, 0.25f);
      C[w].assign(static_cast<size_t>(sh.M) * sh.N, 0.0f);
    }
    auto run = [&] {
      pool.parallel_for(pool.size(), [&](int b, int e, int) {
        for (int w = b; w < e; ++w)
          cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, sh.M, sh.N, sh.K, 1.0f, A[w].data(), sh.K, W[w].data(),
                      sh.K, 0.0f, C[w].data(), sh.N);
      });
    };
    run();
    const int reps = 5;
    const auto t0 = Clock::now();
    for (int r = 0; r < reps; ++r) run();
    const double t = seconds_since(t0) / reps;
    flop += 2.0 * sh.M * sh.K * sh.N * sh.count * pool.size();
    sec += t * sh.count;
  }
  return flop / sec * 1e-9;
}

// Engine forward and the OpenBLAS pass over the same shapes, alternated `pairs` times so both
// see the same neighbours on a shared host; returns engine GFLOP/s over OpenBLAS GFLOP/s, each
// from its summed time. The fair ratio under load: a few seconds apart, the two can see
// machines twice as busy.
double paired_fraction(const motus::Model& model, motus::ThreadPool& pool, int B2, int T, motus::ops::Precision prec,
                       int pairs) {
  const auto& c = model.config();
  const auto shapes = forward_shapes(c, B2, T);
  struct Buf {
    std::vector<float> A, W, C;
  };
  std::vector<std::vector<Buf>> bufs(shapes.size(), std::vector<Buf>(pool.size()));
  for (size_t i = 0; i < shapes.size(); ++i)
    for (auto& b : bufs[i]) {
      b.A.assign(static_cast<size_t>(shapes[i].M) * shapes[i].K, 0.5f);
      b.W.assign(static_cast<size_t>(shapes[i].N) * shapes[i].K, 0.25f);
      b.C.assign(static_cast<size_t>(shapes[i].M) * shapes[i].N, 0.0f);
    }
  double blas_flop = 0;
  for (const Shape& sh : shapes) blas_flop += 2.0 * sh.M * sh.K * sh.N * sh.count * pool.size();
  auto blas_pass = [&] {
    for (size_t i = 0; i < shapes.size(); ++i) {
      const Shape& sh = shapes[i];
      for (int n = 0; n < sh.count; ++n)
        pool.parallel_for(pool.size(), [&](int b, int e, int) {
          for (int w = b; w < e; ++w)
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, sh.M, sh.N, sh.K, 1.0f, bufs[i][w].A.data(), sh.K,
                        bufs[i][w].W.data(), sh.K, 0.0f, bufs[i][w].C.data(), sh.N);
        });
    }
  };
  motus::Graph graph(model);
  graph.prepare(prec);
  motus::Arena arena(graph.scratch_bytes(B2, T));
  std::vector<motus::Arena> scratch(pool.size());
  for (auto& a : scratch) a.reserve(sizeof(float) * graph.worker_scratch_floats(T));
  motus::ops::OpContext ctx{pool, scratch};
  std::mt19937 rng(5);
  std::normal_distribution<float> nd;
  std::vector<float> x(static_cast<size_t>(B2) * T * c.rep_dim), a(static_cast<size_t>(B2) * T * c.audio_dim);
  for (auto& v : x) v = nd(rng);
  for (auto& v : a) v = nd(rng);
  std::vector<float> t(B2, 500.0f), keep(B2, 0.0f), out(x.size());
  keep[0] = 1.0f;
  std::vector<int> zero(B2, 0);
  motus::ForwardInputs in;
  in.batch = B2, in.frames = T, in.x_t = x.data(), in.t = t.data(), in.audio = a.data();
  in.emotion = zero.data(), in.identity = zero.data(), in.keep = keep.data();
  graph.forward(in, out.data(), arena, ctx, prec);
  blas_pass();
  double te = 0, tb = 0;
  for (int r = 0; r < pairs; ++r) {
    auto t0 = Clock::now();
    graph.forward(in, out.data(), arena, ctx, prec);
    te += seconds_since(t0);
    t0 = Clock::now();
    blas_pass();
    tb += seconds_since(t0);
  }
  const double engine = B2 * model.flops_per_forward(T) * pairs / te, blas = blas_flop * pairs / tb;
  return engine / blas;
}

struct Timing {
  double ms_per_step, ms_per_forward, gflops;
};

// ms per denoising step (guided unless guidance is 1) from a full DDIM run of one window, and the forward alone.
Timing time_config(const motus::Model& model, motus::ThreadPool& pool, int frames, int steps, float guidance,
                   const std::string& precision) {
  const auto& c = model.config();
  std::vector<float> feats(static_cast<size_t>(frames) * c.audio_dim);
  std::mt19937 rng(1);
  std::normal_distribution<float> nd;
  for (auto& f : feats) f = nd(rng);
  motus::Generator gen(model, pool, {1, frames});
  motus::WindowRequest req;
  req.features = feats.data();
  req.frames = frames;
  req.seed = 7;
  motus::SamplerSettings s{motus::Sampler::Ddim, std::min(2, steps), guidance, motus::ops::parse_precision(precision, "--precision")};
  gen.generate(std::span(&req, 1), s);  // warm-up: page in weights, fill caches
  const auto f0 = gen.stats().forward_seconds;
  const auto g0 = gen.stats().gflop;
  s.steps = steps;
  const auto t0 = Clock::now();
  gen.generate(std::span(&req, 1), s);
  const double total = seconds_since(t0);
  const double fsec = gen.stats().forward_seconds - f0;
  return {1e3 * total / steps, 1e3 * fsec / steps, (gen.stats().gflop - g0) / fsec};
}

// Largest angle (degrees) between the local joint rotations of two decoded clips, and the mean.
std::pair<double, double> joint_angle_diff(const motus::MotionClip& a, const motus::MotionClip& b) {
  double mx = 0, sum = 0;
  long n = 0;
  for (int f = 0; f < std::min(a.frames(), b.frames()); ++f)
    for (int j = 0; j < motus::kCanonicalBones; ++j) {
      const double d = std::min(1.0, std::fabs(static_cast<double>(glm::dot(a.rot(f, j), b.rot(f, j)))));
      const double deg = 2.0 * std::acos(d) * 180.0 / M_PI;
      mx = std::max(mx, deg);
      sum += deg;
      ++n;
    }
  return {mx, n ? sum / n : 0.0};
}

int run_bench(const Params& params) {
  Params p = params;
  const motus::ops::Precision requested = motus::ops::parse_precision(p.precision, "--precision");
  if (p.frames < 1 || p.steps < 0 || p.rounds < 1 || p.pairs < 1)
    throw motus::InputError("bench model", "bad --frames/--steps/--rounds/--pairs");
  if (p.live_frames < 2 || p.live_hop < 1 || p.live_hop >= p.live_frames || p.live_steps < 0 || p.live_threads < 1)
    throw motus::InputError("bench model", "bad --live-frames/--live-hop/--live-steps/--live-threads (need 1 <= hop < frames)");
  std::string precision = motus::ops::precision_name(requested);
  if (!motus::Generator::supports_precision(precision)) {
    std::printf("--precision %s needs AVX512_BF16, which is not available here (%s): running fp32 instead\n", precision.c_str(),
                motus::ops::cpu_isa_summary().c_str());
    precision = "fp32";
  }
  const bool bf16 = precision == "bf16";
  const int threads = p.threads > 0 ? p.threads : motus::ThreadPool::hardware_threads();
  auto model = motus::Model::load(p.model);
  const auto& c = model->config();
  if (p.steps == 0) p.steps = c.default_steps(false);  // the model's (render's) default
  if (p.live_steps == 0) p.live_steps = c.default_steps(true);
  const float guidance = p.guidance >= 0 ? p.guidance : c.default_guidance(false);
  const float live_guidance = p.live_guidance >= 0 ? p.live_guidance : c.default_guidance(true);
  motus::ThreadPool pool(threads);
  motus::ThreadPool live_pool(p.live_threads);
  const int B2 = guidance != 1.0f ? 2 : 1;
  const int live_B2 = live_guidance != 1.0f ? 2 : 1;

  // Engine and baselines interleaved over a few rounds, the best of each kept: neighbours on a
  // shared host slow some rounds down, and the best round is the one closest to the machine.
  auto best = [](Timing& b, const Timing& t) {
    if (b.ms_per_step == 0 || t.ms_per_step < b.ms_per_step) b = t;
  };
  // The fraction of OpenBLAS is taken per round (engine run right before its baseline, so both
  // see the same neighbours) and the median of the rounds reported.
  Timing off{}, live{}, off32{}, live32{};
  double blas = 0;
  std::vector<double> fraction, fraction32;
  const auto shapes = forward_shapes(c, B2, p.frames);
  for (int r = 0; r < p.rounds; ++r) {
    const Timing o = time_config(*model, pool, p.frames, p.steps, guidance, precision);
    const double b = blas_gflops(pool, shapes);
    fraction.push_back(o.gflops / b);
    best(off, o);
    blas = std::max(blas, b);
    best(live, time_config(*model, live_pool, p.live_frames, p.live_steps, live_guidance, precision));
    if (bf16) {
      const Timing o32 = time_config(*model, pool, p.frames, p.steps, guidance, "fp32");
      fraction32.push_back(o32.gflops / blas_gflops(pool, shapes));
      best(off32, o32);
      best(live32, time_config(*model, live_pool, p.live_frames, p.live_steps, live_guidance, "fp32"));
    }
  }
  const double paired = paired_fraction(*model, pool, B2, p.frames, motus::ops::parse_precision(precision), p.pairs);
  const double paired32 = bf16 ? paired_fraction(*model, pool, B2, p.frames, motus::ops::Precision::fp32, p.pairs) : 0;
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  // Real-time factor = compute time / duration of the new motion a window adds (< 1 is faster
  // than real time). Offline: 300-frame windows, stride 270. Live: a window every hop frames, so
  // a window has hop / fps seconds (its budget) before the next one is due; RTF >= 1 means the
  // stream falls behind and every window is a deadline miss.
  const double fps = c.fps;
  const double rtf_off = off.ms_per_step * p.steps / 1e3 / (std::max(p.frames - 30, 1) / fps);
  const double live_ms_window = live.ms_per_step * p.live_steps, live_budget_ms = 1e3 * p.live_hop / fps;
  const double rtf_live = live_ms_window / live_budget_ms;

  nlohmann::json j;
  j["model"] = p.model;
  j["parameters"] = model->parameter_count();
  j["threads"] = threads;
  j["precision"] = precision;
  j["precision_requested"] = p.precision;
  j["cpu_isa"] = motus::ops::cpu_isa_summary();
  j["kernel_isa"] = motus::ops::kernel_isa_name(motus::ops::kernel_isa());  // the path that ran
  j["steps"] = p.steps;
  j["frames"] = p.frames;
  j["guidance"] = guidance;
  j["rounds"] = p.rounds;
  j["ms_per_step"] = off.ms_per_step;
  j["ms_per_forward"] = off.ms_per_forward;
  j["rtf"] = rtf_off;
  j["gflops"] = off.gflops;
  j["live"] = {{"frames", p.live_frames},        {"hop", p.live_hop},           {"steps", p.live_steps},
               {"guidance", live_guidance},      {"threads", p.live_threads},   {"ms_per_step", live.ms_per_step},
               {"ms_per_window", live_ms_window}, {"budget_ms", live_budget_ms}, {"rtf", rtf_live},
               {"gflops", live.gflops}};
  j["blas_gflops"] = blas;
  j["fraction_of_blas"] = paired;
  j["fraction_of_blas_rounds"] = fraction;  // per round, engine sampler vs a later baseline pass

  std::printf("model %s: %zu parameters, %d threads, %s (%s), DDIM %d steps, guidance %.1f, best of %d rounds\n",
              p.model.c_str(), model->parameter_count(), threads, precision.c_str(),
              motus::ops::cpu_isa_summary().c_str(), p.steps, guidance, p.rounds);
  std::printf("offline T=%d: %.2f ms/step (forward %.2f), %.1f GFLOP/s, RTF %.3f (%s real time)\n", p.frames,
              off.ms_per_step, off.ms_per_forward, off.gflops, rtf_off, rtf_off < 1 ? "faster than" : "slower than");
  std::printf("live    T=%d, a window every %d frames, DDIM %d steps, guidance %.2f, %d thread%s: %.2f ms/window "
              "(%.2f ms/step), %.1f GFLOP/s, budget %.1f ms a window, RTF %.3f (%s)\n",
              p.live_frames, p.live_hop, p.live_steps, live_guidance, p.live_threads, p.live_threads == 1 ? "" : "s",
              live_ms_window, live.ms_per_step, live.gflops, live_budget_ms, rtf_live,
              rtf_live < 1 ? "keeps up" : "falls behind: every window would miss its deadline");
  std::printf("baseline OpenBLAS fp32 sgemm on the forward's shapes: %.1f GFLOP/s (best round); engine forward reaches "
              "%.0f%% of it (%d alternated forward/baseline pairs; per-round median %.0f%%)\n",
              blas, 100 * paired, p.pairs, 100 * median(fraction));

  if (bf16) {
    j["fp32"] = {{"ms_per_step", off32.ms_per_step},
                 {"gflops", off32.gflops},
                 {"live_ms_per_step", live32.ms_per_step},
                 {"fraction_of_blas", paired32}};
    j["speedup_vs_fp32"] = off32.ms_per_step / off.ms_per_step;
    j["live"]["speedup_vs_fp32"] = live32.ms_per_step / live.ms_per_step;
    std::printf("fp32 path: %.2f ms/step offline, %.2f live; bf16 is %.2fx / %.2fx faster\n", off32.ms_per_step,
                live32.ms_per_step, off32.ms_per_step / off.ms_per_step, live32.ms_per_step / live.ms_per_step);
    // Where the difference matters: the sampled motion, bf16 vs fp32 from the same noise and
    // the same speech, decoded to joint rotations.
    const std::vector<float> audio = motus::load_audio_16k(p.audio);
    std::vector<float> feats = motus::extract_features(audio.data(), audio.size());
    const int T = std::min<int>(p.frames, static_cast<int>(feats.size() / c.audio_dim));
    if (T < 1) throw motus::InputError(p.audio, "too short for one frame of features");
    motus::Generator gen(*model, pool, {1, T});
    motus::WindowRequest req;
    req.features = feats.data();
    req.frames = T;
    req.seed = 11;
    motus::SamplerSettings s{motus::Sampler::Ddim, p.steps, guidance, motus::ops::Precision::fp32};
    const auto rep32 = gen.generate(std::span(&req, 1), s);
    s.precision = motus::ops::Precision::bf16;
    const auto rep16 = gen.generate(std::span(&req, 1), s);
    const auto clip32 = motus::decode(rep32[0], T, fps), clip16 = motus::decode(rep16[0], T, fps);
    const auto [mx, mean] = joint_angle_diff(clip32, clip16);
    double root = 0;
    for (int f = 0; f < T; ++f)
      root = std::max(root, static_cast<double>(glm::length(clip32.root_positions[f] - clip16.root_positions[f])));
    j["max_joint_angle_diff_deg"] = mx;
    j["mean_joint_angle_diff_deg"] = mean;
    j["max_root_position_diff_m"] = root;
    j["angle_diff_window"] = {{"audio", p.audio}, {"frames", T}, {"steps", p.steps}, {"seed", 11}};
    std::printf("bf16 vs fp32 sampled motion (%s, %d frames, same noise): max joint angle diff %.3f deg, mean %.4f deg, "
                "max root position diff %.4f m\n",
                p.audio.c_str(), T, mx, mean, root);
  }

  if (p.compare_torch) {
    namespace fs = std::filesystem;
    const std::string py = std::string(MOTUS_SOURCE_DIR) + "/.venv/bin/python";
    const std::string script = std::string(MOTUS_SOURCE_DIR) + "/bench/torch_forward.py";
    if (!fs::exists(py)) throw motus::RuntimeError("--compare-torch needs " + py + " (make setup)");
    struct Case {
      int frames, B2, threads;
      motus::ThreadPool* pool;
      bool offline;
    };
    for (const Case& k : {Case{p.frames, B2, threads, &pool, true}, Case{p.live_frames, live_B2, p.live_threads, &live_pool, false}}) {
      const int frames = k.frames, batch = k.B2, n_threads = k.threads;  // this case's, not the offline ones above
      motus::ThreadPool& case_pool = *k.pool;
      const fs::path dir = fs::temp_directory_path() / ("motus_bench_" + std::to_string(::getpid()));
      fs::create_directories(dir);
      std::mt19937 rng(3);
      std::normal_distribution<float> nd;
      auto vec = [&](size_t n) {
        std::vector<float> v(n);
        for (auto& x : v) x = nd(rng);
        return v;
      };
      auto x = vec(static_cast<size_t>(batch) * frames * c.rep_dim), a = vec(static_cast<size_t>(batch) * frames * c.audio_dim);
      std::vector<float> t(batch, 500.0f), keep(batch, 0.0f), emof(batch, 0.0f), idf(batch, 0.0f);
      keep[0] = 1.0f;
      auto wr = [&](const char* name, const std::vector<float>& v) {
        std::ofstream o(dir / name, std::ios::binary);
        o.write(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
      };
      wr("x_t.f32", x), wr("audio.f32", a), wr("t.f32", t), wr("keep.f32", keep), wr("emotion.f32", emof),
          wr("identity.f32", idf);
      std::ofstream(dir / "shape.json") << nlohmann::json{{"batch", batch}, {"frames", frames}, {"rep_dim", c.rep_dim},
                                                            {"audio_dim", c.audio_dim}}
                                                   .dump();
      // The engine on the same inputs.
      motus::Graph graph(*model);
      graph.prepare(motus::ops::parse_precision(precision));
      motus::Arena arena(graph.scratch_bytes(batch, frames));
      std::vector<motus::Arena> scratch(case_pool.size());
      for (auto& s : scratch) s.reserve(sizeof(float) * graph.worker_scratch_floats(frames));
      motus::ops::OpContext ctx{case_pool, scratch};
      std::vector<int> emo(batch, 0), id(batch, 0);
      motus::ForwardInputs in;
      in.batch = batch, in.frames = frames, in.x_t = x.data(), in.t = t.data(), in.audio = a.data();
      in.emotion = emo.data(), in.identity = id.data(), in.keep = keep.data();
      std::vector<float> out(static_cast<size_t>(batch) * frames * c.rep_dim);
      const auto prec = motus::ops::parse_precision(precision);
      graph.forward(in, out.data(), arena, ctx, prec);
      std::vector<double> times;
      for (int r = 0; r < p.repeats; ++r) {
        const auto t0 = Clock::now();
        graph.forward(in, out.data(), arena, ctx, prec);
        times.push_back(seconds_since(t0));
      }
      std::sort(times.begin(), times.end());
      const double ms_engine = 1e3 * times.front();  // best run, as the PyTorch side reports
      const std::string cmd = py + " " + script + " '" + p.model + "' '" + dir.string() + "' " +
                              std::to_string(n_threads) + " " + std::to_string(p.repeats);
      FILE* f = popen(cmd.c_str(), "r");
      if (!f) throw motus::RuntimeError("cannot run " + py);
      std::string line;
      char buf[4096];
      while (fgets(buf, sizeof buf, f)) line += buf;
      const int rc = pclose(f);
      if (rc != 0) throw motus::RuntimeError("the PyTorch comparison failed (" + cmd + ")");
      const auto tj = nlohmann::json::parse(line.substr(line.rfind('{')));
      std::vector<float> ref(out.size());
      std::ifstream(dir / "out.f32", std::ios::binary).read(reinterpret_cast<char*>(ref.data()), ref.size() * 4);
      double md = 0;
      for (size_t i = 0; i < out.size(); ++i) md = std::max(md, static_cast<double>(std::fabs(out[i] - ref[i])));
      fs::remove_all(dir);
      const double ms_torch = tj["ms_per_forward"].get<double>();
      std::printf("vs PyTorch eager fp32 %s T=%d (%d thread%s, batch %d = one %s step): engine %s %.2f ms, torch %.2f ms, "
                  "speedup %.2fx, max abs diff %.2e\n",
                  k.offline ? "offline" : "live", frames, n_threads, n_threads == 1 ? "" : "s", batch,
                  batch == 2 ? "guided" : "unguided", precision.c_str(), ms_engine, ms_torch, ms_torch / ms_engine, md);
      nlohmann::json cmp = {{"frames", frames},       {"ms_engine", ms_engine}, {"ms_torch", ms_torch},
                            {"speedup_vs_torch", ms_torch / ms_engine}, {"max_abs_diff", md},
                            {"ms_torch_median", tj.value("ms_median", ms_torch)},
                            {"ms_engine_median", 1e3 * times[times.size() / 2]}};
      if (k.offline) {
        j["speedup_vs_torch"] = ms_torch / ms_engine;
        j["max_abs_diff"] = md;
        j["torch"] = cmp;
      } else {
        j["live"]["speedup_vs_torch"] = ms_torch / ms_engine;
        j["live"]["max_abs_diff"] = md;
      }
    }
  }
  j["peak_rss_mb"] = peak_rss_mb();
  std::printf("peak RSS %.1f MB\n", j["peak_rss_mb"].get<double>());
  if (!p.json_out.empty()) {
    std::ofstream o(p.json_out);
    if (!o) throw motus::InputError(p.json_out, "cannot write JSON output");
    o << j.dump(2) << "\n";
  }
  return 0;
}

motus::cli::BenchSubject bench_model("model", [](CLI::App& app) {
  app.description("Denoiser speed: ms per step, real-time factor, GFLOP/s vs OpenBLAS, optional PyTorch comparison");
  auto p = std::make_shared<Params>();
  app.add_option("--model", p->model, "weights file")->capture_default_str();
  app.add_option("--steps", p->steps, "offline DDIM steps (0 = the model's offline default)")->capture_default_str();
  app.add_option("--frames", p->frames, "offline window frames")->capture_default_str();
  app.add_option("--live-frames", p->live_frames, "live window frames (default: the live plan's)")->capture_default_str();
  app.add_option("--live-hop", p->live_hop, "frames between live windows (default: the live plan's)")->capture_default_str();
  app.add_option("--live-steps", p->live_steps, "live DDIM steps (0 = the model's live default)")->capture_default_str();
  app.add_option("--live-guidance", p->live_guidance, "live omega (default: the model's live weight)");
  app.add_option("--live-threads", p->live_threads, "live model threads (default: motus live's)")->capture_default_str();
  app.add_option("--threads", p->threads, "worker threads (0 = all cores)")->capture_default_str();
  app.add_option("--guidance", p->guidance, "offline omega (default: the model's)");
  app.add_option("--precision", p->precision, "fp32 | bf16 (bf16 needs AVX512_BF16; else fp32 runs, said so)")
      ->capture_default_str();
  app.add_option("--repeats", p->repeats, "timed forwards for the PyTorch comparison (best kept)")->capture_default_str();
  app.add_option("--rounds", p->rounds, "interleaved timing rounds (engine, fp32, OpenBLAS); the best is kept")
      ->capture_default_str();
  app.add_option("--pairs", p->pairs, "alternated forward / OpenBLAS pairs for fraction_of_blas")->capture_default_str();
  app.add_option("--audio", p->audio, "speech for the bf16-vs-fp32 motion comparison")->capture_default_str();
  app.add_flag("--compare-torch", p->compare_torch, "also time the PyTorch model (.venv) on the same inputs");
  app.add_option("--json", p->json_out, "write the figures as JSON");
  return [p]() { return run_bench(*p); };
});

}  // namespace
