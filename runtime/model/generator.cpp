#include "runtime/model/generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "runtime/logger.h"

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/model/cpu_features.h"
#include "runtime/model/exemplar_source.h"
#include "runtime/model/graph.h"
#include "runtime/model/model.h"
#include "runtime/model/noise.h"
#include "runtime/model/retrieval_terms.h"
#include "runtime/model/sampler.h"
#include "runtime/thread_pool.h"

namespace motus {

struct Generator::Impl {
  const Model& model;
  ThreadPool& pool;
  GeneratorOptions opt;
  Graph& graph;  // the model's shared packed weights
  DiffusionSampler sampler;
  Arena arena;
  std::vector<Arena> worker_scratch;
  GeneratorStats stats;
  bool warned_bf16 = false;

  // One batch of equal-length windows in flight: its requests and its buffers (normalised space,
  // from the Generator's arena). Rows [0, B) are the conditional pass, [B, 2B) guidance's
  // unconditional one.
  struct Chunk {
    const WindowRequest* req = nullptr;
    int B = 0, T = 0, B2 = 0;
    long n = 0;  // B x T x rep_dim
    bool guided = false, any_known = false;
    float *x, *x0, *noise, *known, *kmask;  // B x T x D; kmask 1 where that element is known
    float *x_in, *x0_all, *audio, *known_in, *kpart;  // B2 rows: the denoiser's batch
    float *tvec, *keep, *present;
    int *emo, *ident;
    // Retrieval (#32): the exemplars (normalised) and where they apply; any_ref false = none.
    bool any_ref = false;
    float *ref, *rmask;
    uint8_t* rparts;  // B x n_parts
  };

  Impl(const Model& m, ThreadPool& p, GeneratorOptions o)
      : model(m), pool(p), opt(o), graph(m.graph()),
        sampler(Schedule::cosine(m.config().diffusion_steps, m.config().cosine_s)) {
    if (opt.max_batch < 1 || opt.max_frames < 1) throw InputError("generator", "max_batch and max_frames must be >= 1");
    plan();
  }

  size_t loop_bytes(int B, int T) const {
    const ModelConfig& c = model.config();
    auto f = [](size_t n) { return Arena::round_up(n * sizeof(float)); };
    const size_t BT = static_cast<size_t>(B) * T, B2 = 2 * B;
    return f(BT * c.rep_dim) * 5 + f(B2 * T * c.rep_dim) * 2 + f(B2 * T * c.audio_dim) + f(B2 * T * c.rep_dim) +
           f(B2 * T * c.n_parts()) + f(B2) * 5 + f(BT * c.rep_dim) * 2 + f(B * c.n_parts()) + 1024;
  }

  void plan() {
    arena.reserve(loop_bytes(opt.max_batch, opt.max_frames) + graph.scratch_bytes(2 * opt.max_batch, opt.max_frames));
    worker_scratch.clear();
    worker_scratch.resize(pool.size());
    for (auto& a : worker_scratch) a.reserve(sizeof(float) * graph.worker_scratch_floats(opt.max_frames));
  }

  // run_chunk's parts, in the order it calls them.
  Chunk alloc_chunk(const WindowRequest* req, int B, int T, bool guided);
  void condition(Chunk& ch, Uncond uncond) const;
  void draw_noise(const Chunk& ch, uint64_t stream, float* out) const;
  void initial_noise(Chunk& ch) const;
  void known_context(Chunk& ch) const;
  void retrieve(Chunk& ch, const SamplerSettings& s);
  ForwardInputs forward_inputs(const Chunk& ch) const;
  void estimate_x0(Chunk& ch, const ForwardInputs& in, int k, float guidance, ops::Precision prec, ops::OpContext& ctx);
  void denoise(Chunk& ch, const SamplerSettings& s, ops::Precision prec, ops::OpContext& ctx);
  void write_outputs(const Chunk& ch, float* const* outs) const;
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
  if (s.retrieval != Retrieval::Off && !s.exemplars)
    throw InputError("generator", "retrieval " + std::string(retrieval_name(s.retrieval)) + " needs an exemplar source");
  if (!(s.retrieval_strength >= 0.0f && s.retrieval_strength <= 1.0f))
    throw InputError("generator", "retrieval strength " + std::to_string(s.retrieval_strength) + " is outside 0..1");
  ops::Precision prec = s.precision;
  if (prec == ops::Precision::bf16 && !Graph::supports(prec)) {
    if (!I.warned_bf16)
      logger().warn("precision bf16 needs AVX512_BF16, which this CPU lacks ({}): running fp32", ops::cpu_isa_summary());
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

namespace {
// The model file's normalisation, the one place it is applied (in: speech and known motion; out:
// the sampled motion).
inline float normalise(float v, const float* mean, const float* sd, int j) { return (v - mean[j]) / sd[j]; }
inline float denormalise(float v, const float* mean, const float* sd, int j) { return v * sd[j] + mean[j]; }
}  // namespace

Generator::Impl::Chunk Generator::Impl::alloc_chunk(const WindowRequest* req, int B, int T, bool guided) {
  const ModelConfig& c = model.config();
  const int D = c.rep_dim, A = c.audio_dim, P = c.n_parts();
  Chunk ch;
  ch.req = req;
  ch.B = B, ch.T = T, ch.guided = guided, ch.B2 = guided ? 2 * B : B;
  ch.n = static_cast<long>(B) * T * D;
  const size_t rows2 = static_cast<size_t>(ch.B2) * T;
  ch.x = arena.alloc<float>(ch.n);
  ch.x0 = arena.alloc<float>(ch.n);
  ch.noise = arena.alloc<float>(ch.n);
  ch.known = arena.alloc<float>(ch.n);
  ch.kmask = arena.alloc<float>(ch.n);
  ch.x_in = arena.alloc<float>(rows2 * D);
  ch.x0_all = arena.alloc<float>(rows2 * D);
  ch.audio = arena.alloc<float>(rows2 * A);
  ch.known_in = arena.alloc<float>(rows2 * D);
  ch.kpart = arena.alloc<float>(rows2 * P);
  ch.tvec = arena.alloc<float>(ch.B2);
  ch.keep = arena.alloc<float>(ch.B2);
  ch.present = arena.alloc<float>(ch.B2);
  ch.emo = arena.alloc<int>(ch.B2);
  ch.ident = arena.alloc<int>(ch.B2);
  ch.ref = arena.alloc<float>(ch.n);
  ch.rmask = arena.alloc<float>(ch.n);
  ch.rparts = arena.alloc<uint8_t>(static_cast<size_t>(B) * P);
  return ch;
}

// The denoiser's conditioning rows: normalised speech (or the empty-speech flag), style and the
// conditional/unconditional flags, for both halves of a guided batch.
void Generator::Impl::condition(Chunk& ch, Uncond uncond) const {
  const ModelConfig& c = model.config();
  const ModelWeights& W = model.weights();
  const int T = ch.T, A = c.audio_dim;
  for (int b = 0; b < ch.B; ++b) {
    const WindowRequest& r = ch.req[b];
    for (int k = 0; k < (ch.guided ? 2 : 1); ++k) {
      const int bb = b + k * ch.B;
      ch.keep[bb] = k == 0 ? 1.0f : 0.0f;
      ch.present[bb] = r.speech && (k == 0 || uncond != Uncond::Speech) ? 1.0f : 0.0f;
      ch.emo[bb] = r.emotion;
      ch.ident[bb] = r.identity;
      float* au = ch.audio + static_cast<long>(bb) * T * A;
      if (!r.speech) {
        std::fill(au, au + static_cast<long>(T) * A, 0.0f);  // replaced by the empty speech token
        continue;
      }
      for (int f = 0; f < T; ++f)
        for (int a = 0; a < A; ++a) au[f * A + a] = normalise(r.features[static_cast<long>(f) * A + a], W.audio_mean, W.audio_std, a);
    }
  }
}

// Stream `stream` (noise.h) of every window's seed, window b at rows [b T, (b+1) T).
void Generator::Impl::draw_noise(const Chunk& ch, uint64_t stream, float* out) const {
  const long per = static_cast<long>(ch.T) * model.config().rep_dim;
  for (int b = 0; b < ch.B; ++b) gaussian_noise(ch.req[b].seed, stream, out + b * per, per);
}

void Generator::Impl::initial_noise(Chunk& ch) const {
  const long per = static_cast<long>(ch.T) * model.config().rep_dim;
  for (int b = 0; b < ch.B; ++b) {
    if (ch.req[b].initial_noise)
      std::memcpy(ch.x + b * per, ch.req[b].initial_noise, sizeof(float) * per);
    else
      gaussian_noise(ch.req[b].seed, 0, ch.x + b * per, per);
  }
}

// Masked completion: the known frames (normalised), the per-part flags the denoiser reads and
// the per-element mask the clamp and the output use.
void Generator::Impl::known_context(Chunk& ch) const {
  const ModelConfig& c = model.config();
  const ModelWeights& W = model.weights();
  const int T = ch.T, D = c.rep_dim, P = c.n_parts();
  ch.any_known = false;
  for (int b = 0; b < ch.B; ++b) {
    const WindowRequest& r = ch.req[b];
    const long off = static_cast<long>(b) * T * D;
    for (int f = 0; f < T; ++f) {
      float* kp = ch.kpart + (static_cast<long>(b) * T + f) * P;
      for (int q = 0; q < P; ++q) {
        const bool kn = r.known && (r.known_parts ? r.known_parts[static_cast<long>(f) * P + q] != 0 : r.known_mask[f] != 0);
        kp[q] = kn ? 1.0f : 0.0f;
        ch.any_known |= kn;
      }
      for (int j = 0; j < D; ++j) {
        const long e = off + static_cast<long>(f) * D + j;
        const bool kn = kp[c.column_part[j]] != 0.0f;
        ch.kmask[e] = kn ? 1.0f : 0.0f;
        ch.known[e] = kn ? normalise(r.known[static_cast<long>(f) * D + j], W.motion_mean, W.motion_std, j) : 0.0f;
      }
    }
    if (ch.guided)
      std::memcpy(ch.kpart + (static_cast<long>(b + ch.B) * T) * P, ch.kpart + static_cast<long>(b) * T * P,
                  sizeof(float) * T * P);
  }
  if (ch.any_known)
    for (int k = 0; k < (ch.guided ? 2 : 1); ++k) std::memcpy(ch.known_in + k * ch.n, ch.known, sizeof(float) * ch.n);
}

// Retrieval (#32): each window's exemplar from s.exemplars, normalised as the model's data, and
// the mask it applies under: the parts its capture has, on frames not clamped as known.
void Generator::Impl::retrieve(Chunk& ch, const SamplerSettings& s) {
  ch.any_ref = false;
  if (s.retrieval == Retrieval::Off || s.retrieval_strength <= 0.0f || !s.exemplars) return;
  const ModelConfig& c = model.config();
  const ModelWeights& W = model.weights();
  const int T = ch.T, D = c.rep_dim, P = c.n_parts();
  const double t0 = thread_cpu_seconds();
  for (int b = 0; b < ch.B; ++b) {
    const long off = static_cast<long>(b) * T * D;
    uint8_t* parts = ch.rparts + static_cast<long>(b) * P;
    const bool got = s.exemplars->retrieve(ch.req[b], ch.ref + off, parts);
    stats.retrievals += got ? 1 : 0;
    for (long e = 0; e < static_cast<long>(T) * D; ++e) {
      const int j = static_cast<int>(e % D);
      const bool on = got && parts[c.column_part[j]] != 0 && ch.kmask[off + e] == 0.0f;
      ch.rmask[off + e] = on ? 1.0f : 0.0f;
      ch.ref[off + e] = on ? normalise(ch.ref[off + e], W.motion_mean, W.motion_std, j) : 0.0f;
      ch.any_ref |= on;
    }
  }
  stats.retrieval_cpu_seconds += thread_cpu_seconds() - t0;
}

ForwardInputs Generator::Impl::forward_inputs(const Chunk& ch) const {
  ForwardInputs in;
  in.batch = ch.B2;
  in.frames = ch.T;
  in.x_t = ch.x_in;
  in.t = ch.tvec;
  in.audio = ch.audio;
  in.emotion = ch.emo;
  in.identity = ch.ident;
  in.keep = ch.keep;
  in.audio_present = ch.present;
  if (ch.any_known) {
    in.known = ch.known_in;
    in.known_part = ch.kpart;
  }
  return in;
}

// ch.x0 = the denoiser's estimate of x0 from ch.x at step k, guidance applied.
void Generator::Impl::estimate_x0(Chunk& ch, const ForwardInputs& in, int k, float guidance, ops::Precision prec,
                                  ops::OpContext& ctx) {
  const long n = ch.n;
  for (int q = 0; q < (ch.guided ? 2 : 1); ++q) std::memcpy(ch.x_in + q * n, ch.x, sizeof(float) * n);
  for (int b = 0; b < ch.B2; ++b) ch.tvec[b] = static_cast<float>(sampler.timestep(k));
  const auto t0 = std::chrono::steady_clock::now();
  graph.forward(in, ch.x0_all, arena, ctx, prec);
  stats.forward_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stats.forwards += ch.B2;
  stats.gflop += ch.B2 * model.flops_per_forward(ch.T) * 1e-9;
  if (ch.guided) {
    const float w = guidance;
    const float* cond = ch.x0_all;
    const float* uncond = ch.x0_all + n;
    for (long e = 0; e < n; ++e) ch.x0[e] = uncond[e] + w * (cond[e] - uncond[e]);
  } else {
    std::memcpy(ch.x0, ch.x0_all, sizeof(float) * n);
  }
  // Guidance is linear, so combining the v outputs first and converting once is the same as
  // converting both passes.
  if (model.config().predicts_v) sampler.x0_from_v(k, ch.x, ch.x0, ch.x0, n);
}

// The reverse chain, one loop for every sampler (sampler.h); noise streams as noise.h numbers them.
void Generator::Impl::denoise(Chunk& ch, const SamplerSettings& s, ops::Precision prec, ops::OpContext& ctx) {
  sampler.set_timesteps(s.kind, s.steps);
  const ForwardInputs in = forward_inputs(ch);
  const Retrieval rag = ch.any_ref ? s.retrieval : Retrieval::Off;
  const float w = s.retrieval_strength;
  int k_first = 0;
  if (rag == Retrieval::Init) {
    // The initial noise (stream 0, already in ch.x) noises the exemplar to the chain's new start.
    // The batch shares one chain, so a window without an exemplar starts there from the mean pose.
    k_first = retrieval_init_step(w, sampler.count());
    const long per = static_cast<long>(ch.T) * model.config().rep_dim;
    for (int b = 0; b < ch.B; ++b)
      retrieval_init(ch.x + b * per, ch.ref + b * per, per, sampler.alpha_bar(k_first));
  }
  for (int k = k_first; k < sampler.count(); ++k) {
    if (ch.any_known || rag == Retrieval::Inpaint) draw_noise(ch, 2 + 2 * k, ch.noise);
    if (ch.any_known) sampler.add_noise(k, ch.known, ch.noise, ch.kmask, ch.x, ch.n);
    if (rag == Retrieval::Inpaint) retrieval_inpaint(ch.x, ch.ref, ch.rmask, ch.noise, ch.n, sampler.alpha_bar(k), w);
    estimate_x0(ch, in, k, s.guidance, prec, ctx);
    // ch.x0 is final here; retrieval guidance pulls it toward the exemplar before the step.
    if (rag == Retrieval::Guide) retrieval_guide(ch.x0, ch.ref, ch.rmask, ch.n, retrieval_guide_weight(w, k, sampler.count()));
    if (sampler.draws_noise(k)) draw_noise(ch, 1 + 2 * k, ch.noise);
    sampler.step(k, ch.x0, ch.noise, ch.x, ch.n);
  }
}

void Generator::Impl::write_outputs(const Chunk& ch, float* const* outs) const {
  const ModelWeights& W = model.weights();
  const int D = model.config().rep_dim;
  for (int b = 0; b < ch.B; ++b) {
    float* o = outs[b];
    const long off = static_cast<long>(b) * ch.T * D;
    for (long e = 0; e < static_cast<long>(ch.T) * D; ++e) {
      const int j = static_cast<int>(e % D);
      // Known frames are returned exactly as given.
      o[e] = ch.kmask[off + e] != 0.0f ? ch.req[b].known[e] : denormalise(ch.x[off + e], W.motion_mean, W.motion_std, j);
    }
  }
}

void Generator::Impl::run_chunk(const WindowRequest* req, float* const* outs, int B, int T, const SamplerSettings& s,
                                ops::Precision prec) {
  arena.reset();
  ops::OpContext ctx{pool, worker_scratch};
  Chunk ch = alloc_chunk(req, B, T, s.guidance != 1.0f);
  condition(ch, s.uncond == Uncond::Model ? model.config().uncond : s.uncond);
  initial_noise(ch);
  known_context(ch);
  retrieve(ch, s);
  denoise(ch, s, prec, ctx);
  write_outputs(ch, outs);
}

}  // namespace motus
