#include "runtime/model/generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include <spdlog/spdlog.h>

#include "runtime/error.h"
#include "runtime/model/cpu_features.h"
#include "runtime/model/graph.h"
#include "runtime/model/model.h"
#include "runtime/model/noise.h"
#include "runtime/model/sampler.h"
#include "runtime/thread_pool.h"

namespace motus {

struct Generator::Impl {
  const Model& model;
  ThreadPool& pool;
  GeneratorOptions opt;
  Graph& graph;  // the model's shared packed weights
  Schedule schedule;
  Arena arena;
  std::vector<Arena> worker_scratch;
  GeneratorStats stats;
  bool warned_bf16 = false;

  Impl(const Model& m, ThreadPool& p, GeneratorOptions o)
      : model(m), pool(p), opt(o), graph(m.graph()), schedule(Schedule::cosine(m.config().diffusion_steps, m.config().cosine_s)) {
    if (opt.max_batch < 1 || opt.max_frames < 1) throw InputError("generator", "max_batch and max_frames must be >= 1");
    plan();
  }

  size_t loop_bytes(int B, int T) const {
    const ModelConfig& c = model.config();
    auto f = [](size_t n) { return Arena::round_up(n * sizeof(float)); };
    const size_t BT = static_cast<size_t>(B) * T, B2 = 2 * B;
    return f(BT * c.rep_dim) * 5 + f(B2 * T * c.rep_dim) * 2 + f(B2 * T * c.audio_dim) + f(B2 * T * c.rep_dim) +
           f(B2 * T) + f(B2) * 4 + f(c.diffusion_steps) + 1024;
  }

  void plan() {
    arena.reserve(loop_bytes(opt.max_batch, opt.max_frames) + graph.scratch_bytes(2 * opt.max_batch, opt.max_frames));
    worker_scratch.clear();
    worker_scratch.resize(pool.size());
    for (auto& a : worker_scratch) a.reserve(sizeof(float) * graph.worker_scratch_floats(opt.max_frames));
  }

  void run_chunk(const WindowRequest* req, float* const* outs, int B, int T, const SamplerSettings& s, ops::Precision prec);
};

Generator::Generator(const Model& model, ThreadPool& pool, GeneratorOptions options)
    : impl_(std::make_unique<Impl>(model, pool, options)) {}
Generator::~Generator() = default;
const GeneratorStats& Generator::stats() const { return impl_->stats; }
int Generator::rep_dim() const { return impl_->model.config().rep_dim; }
bool Generator::supports_precision(const std::string& p) { return Graph::supports(ops::parse_precision(p, "generator")); }

std::vector<std::vector<float>> Generator::generate(std::span<const WindowRequest> requests,
                                                    const SamplerSettings& settings) {
  std::vector<std::vector<float>> out(requests.size());
  std::vector<float*> ptrs(requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    out[i].resize(static_cast<size_t>(std::max(requests[i].frames, 0)) * rep_dim());
    ptrs[i] = out[i].data();
  }
  generate_into(requests, settings, ptrs);
  return out;
}

void Generator::generate_into(std::span<const WindowRequest> requests, const SamplerSettings& settings,
                              std::span<float* const> outputs) {
  Impl& I = *impl_;
  const ModelConfig& c = I.model.config();
  const SamplerSettings& s = settings;
  if (s.steps <= 0 || s.guidance < 0)
    throw InputError("generator", "sampler settings not resolved (steps " + std::to_string(s.steps) +
                                      "): ask resolve_sampler for the model's defaults");
  if (outputs.size() != requests.size()) throw InputError("generator", "one output buffer per request is needed");
  if (s.kind == Sampler::Ddim && (s.steps < 1 || s.steps > c.diffusion_steps))
    throw InputError("generator", "ddim steps must be in 1.." + std::to_string(c.diffusion_steps));
  if (s.kind == Sampler::Ddpm && s.steps > c.diffusion_steps)
    throw InputError("generator", "ddpm steps must be at most " + std::to_string(c.diffusion_steps));
  if (!std::isfinite(s.guidance)) throw InputError("generator", "guidance must be finite");
  ops::Precision prec = s.precision;
  if (prec == ops::Precision::bf16 && !Graph::supports(prec)) {
    if (!I.warned_bf16)
      spdlog::warn("precision bf16 needs AVX512_BF16, which this CPU lacks ({}): running fp32", ops::cpu_isa_summary());
    I.warned_bf16 = true;
    prec = ops::Precision::fp32;
  }
  I.graph.prepare(prec);  // packs bf16 weights on first use (outside the steady state)
  I.stats.precision = ops::precision_name(prec);
  for (const WindowRequest& r : requests) {
    if (r.frames < 1 || r.frames > 2 * c.max_frames)
      throw InputError("generator", "window of " + std::to_string(r.frames) + " frames (1.." +
                                        std::to_string(2 * c.max_frames) + " supported)");
    if (r.speech && !r.features) throw InputError("generator", "window without speech features");
    if (r.emotion < 0 || r.emotion >= static_cast<int>(c.emotions.size()))
      throw InputError("generator", "emotion index " + std::to_string(r.emotion) + " out of range");
    if (r.identity < 0 || r.identity >= static_cast<int>(c.identities.size()))
      throw InputError("generator", "identity index " + std::to_string(r.identity) + " out of range");
    if (!r.known != !(r.known_mask || r.known_parts))
      throw InputError("generator", "known and known_mask (or known_parts) go together");
  }
  // Consecutive windows of equal length are denoised as one batch (at most max_batch).
  size_t i = 0;
  while (i < requests.size()) {
    size_t j = i + 1;
    while (j < requests.size() && requests[j].frames == requests[i].frames && static_cast<int>(j - i) < I.opt.max_batch)
      ++j;
    const int B = static_cast<int>(j - i), T = requests[i].frames;
    if (B > I.opt.max_batch || T > I.opt.max_frames) {
      I.opt.max_batch = std::max(I.opt.max_batch, B);
      I.opt.max_frames = std::max(I.opt.max_frames, T);
      I.plan();
    }
    I.run_chunk(&requests[i], &outputs[i], B, T, s, prec);
    i = j;
  }
}

void Generator::Impl::run_chunk(const WindowRequest* req, float* const* outs, int B, int T, const SamplerSettings& s,
                                ops::Precision prec) {
  const ModelConfig& c = model.config();
  const ModelWeights& W = model.weights();
  const int D = c.rep_dim, A = c.audio_dim;
  const bool guided = s.guidance != 1.0f;
  const int B2 = guided ? 2 * B : B;
  const long n = static_cast<long>(B) * T * D;
  arena.reset();
  ops::OpContext ctx{pool, worker_scratch};

  float* x = arena.alloc<float>(n);
  float* x0 = arena.alloc<float>(n);
  float* noise = arena.alloc<float>(n);
  float* known = arena.alloc<float>(n);
  float* kmask = arena.alloc<float>(n);  // per element, 1 where that frame's part is known
  float* x_in = arena.alloc<float>(static_cast<size_t>(B2) * T * D);
  float* x0_all = arena.alloc<float>(static_cast<size_t>(B2) * T * D);
  float* audio = arena.alloc<float>(static_cast<size_t>(B2) * T * A);
  float* known_in = arena.alloc<float>(static_cast<size_t>(B2) * T * D);
  const int P = c.n_parts();
  float* kpart = arena.alloc<float>(static_cast<size_t>(B2) * T * P);
  float* tvec = arena.alloc<float>(B2);
  float* keep = arena.alloc<float>(B2);
  float* present = arena.alloc<float>(B2);
  const Uncond uncond = s.uncond == Uncond::Model ? c.uncond : s.uncond;
  int* emo = arena.alloc<int>(B2);
  int* ident = arena.alloc<int>(B2);
  int* ts = arena.alloc<int>(c.diffusion_steps);

  bool any_known = false;
  for (int b = 0; b < B; ++b) {
    const WindowRequest& r = req[b];
    const long off = static_cast<long>(b) * T * D;
    for (int k = 0; k < (guided ? 2 : 1); ++k) {
      const int bb = b + k * B;
      keep[bb] = k == 0 ? 1.0f : 0.0f;
      present[bb] = r.speech && (k == 0 || uncond != Uncond::Speech) ? 1.0f : 0.0f;
      emo[bb] = r.emotion;
      ident[bb] = r.identity;
      float* au = audio + static_cast<long>(bb) * T * A;
      if (!r.speech) {
        std::fill(au, au + static_cast<long>(T) * A, 0.0f);  // replaced by the empty speech token
        continue;
      }
      for (int f = 0; f < T; ++f)
        for (int a = 0; a < A; ++a)
          au[f * A + a] = (r.features[static_cast<long>(f) * A + a] - W.audio_mean[a]) / W.audio_std[a];
    }
    if (r.initial_noise)
      std::memcpy(x + off, r.initial_noise, sizeof(float) * T * D);
    else
      gaussian_noise(r.seed, 0, x + off, static_cast<long>(T) * D);
    for (int f = 0; f < T; ++f) {
      float* kp = kpart + (static_cast<long>(b) * T + f) * P;
      for (int q = 0; q < P; ++q) {
        const bool kn = r.known && (r.known_parts ? r.known_parts[static_cast<long>(f) * P + q] != 0 : r.known_mask[f] != 0);
        kp[q] = kn ? 1.0f : 0.0f;
        any_known |= kn;
      }
      for (int j = 0; j < D; ++j) {
        const long e = off + static_cast<long>(f) * D + j;
        const bool kn = kp[c.column_part[j]] != 0.0f;
        kmask[e] = kn ? 1.0f : 0.0f;
        known[e] = kn ? (r.known[static_cast<long>(f) * D + j] - W.motion_mean[j]) / W.motion_std[j] : 0.0f;
      }
    }
    if (guided) std::memcpy(kpart + (static_cast<long>(b + B) * T) * P, kpart + static_cast<long>(b) * T * P, sizeof(float) * T * P);
  }
  if (any_known)
    for (int k = 0; k < (guided ? 2 : 1); ++k) std::memcpy(known_in + k * n, known, sizeof(float) * n);

  // Steps, largest first (respaced; ddpm with steps <= 0 or N is the full chain).
  int nts = 0;
  {
    const int want = (s.kind == Sampler::Ddpm && s.steps <= 0) ? c.diffusion_steps : s.steps;
    nts = respaced_timesteps_into(c.diffusion_steps, want, ts);
    std::reverse(ts, ts + nts);
  }

  ForwardInputs in;
  in.batch = B2;
  in.frames = T;
  in.x_t = x_in;
  in.t = tvec;
  in.audio = audio;
  in.emotion = emo;
  in.identity = ident;
  in.keep = keep;
  in.audio_present = present;
  if (any_known) {
    in.known = known_in;
    in.known_part = kpart;
  }
  const auto& ac = schedule.alphas_cumprod;
  for (int k = 0; k < nts; ++k) {
    const int t = ts[k], tp = k + 1 < nts ? ts[k + 1] : -1;
    const double ab = ac[t], abp = tp >= 0 ? ac[tp] : 1.0;
    if (any_known) {
      for (int b = 0; b < B; ++b) gaussian_noise(req[b].seed, 2 + 2 * k, noise + static_cast<long>(b) * T * D, static_cast<long>(T) * D);
      clamp_known(x, known, kmask, noise, n, ab);
    }
    for (int q = 0; q < (guided ? 2 : 1); ++q) std::memcpy(x_in + q * n, x, sizeof(float) * n);
    for (int b = 0; b < B2; ++b) tvec[b] = static_cast<float>(t);
    const auto t0 = std::chrono::steady_clock::now();
    graph.forward(in, x0_all, arena, ctx, prec);
    stats.forward_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    stats.forwards += B2;
    stats.gflop += B2 * model.flops_per_forward(T) * 1e-9;
    if (guided) {
      const float w = s.guidance;
      for (long e = 0; e < n; ++e) x0[e] = x0_all[n + e] + w * (x0_all[e] - x0_all[n + e]);
    } else {
      std::memcpy(x0, x0_all, sizeof(float) * n);
    }
    if (c.predicts_v) {
      // Guidance is linear, so combining the v outputs first and converting once is the same as
      // converting both passes.
      const float sab = static_cast<float>(std::sqrt(ab)), s1ab = static_cast<float>(std::sqrt(1.0 - ab));
      for (long e = 0; e < n; ++e) x0[e] = sab * x[e] - s1ab * x0[e];
    }
    if (tp < 0) {
      std::memcpy(x, x0, sizeof(float) * n);
      break;
    }
    if (s.kind == Sampler::Ddim) {
      ddim_step(x, x0, n, ab, abp, x);
    } else {
      for (int b = 0; b < B; ++b) gaussian_noise(req[b].seed, 1 + 2 * k, noise + static_cast<long>(b) * T * D, static_cast<long>(T) * D);
      ddpm_step(x, x0, noise, n, ab, abp, x);
    }
  }
  for (int b = 0; b < B; ++b) {
    float* o = outs[b];
    const long off = static_cast<long>(b) * T * D;
    for (long e = 0; e < static_cast<long>(T) * D; ++e) {
      const int j = static_cast<int>(e % D);
      // Known frames are returned exactly as given.
      o[e] = kmask[off + e] != 0.0f ? req[b].known[e] : x[off + e] * W.motion_std[j] + W.motion_mean[j];
    }
  }
}

}  // namespace motus
