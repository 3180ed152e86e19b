// The batch API the streaming scheduler drives: a set of windows (speech features, style,
// optional known frames) in, de-normalised motion representation out. One Generator owns the
// per-model scratch (arenas sized at construction) and borrows the immutable Model and the
// caller's ThreadPool; it is not thread-safe (one per stream).
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/model/cpu_features.h"
#include "runtime/model/exemplar_source.h"
#include "runtime/model/sampler_options.h"

namespace motus {

class Model;
class ThreadPool;
class ExemplarSource;  // runtime/model/exemplar_source.h

struct WindowRequest {
  const float* features = nullptr;  // frames x 109 speech features (runtime/stream/features.h); may be null when !speech
  int frames = 0;
  int emotion = 0, identity = 0;  // indices into ModelConfig::emotions / identities
  uint64_t seed = 0;              // all noise of this window comes from this seed (see noise.h)
  // Masked completion: frames whose mask byte is 1 are clamped to `known` (frames x rep_dim,
  // de-normalised, as motion `encode` gives it) at every step. Both null = free generation.
  const float* known = nullptr;
  const uint8_t* known_mask = nullptr;
  // Optional, with `known`: frames x n_parts flags (LMM body parts, ModelConfig::part_names
  // order), 1 where that part of that frame is known. Replaces known_mask (which then may be
  // null): a frame can keep some parts and regenerate the others (part completion).
  const uint8_t* known_parts = nullptr;
  // false: the window has no speech (motion-only completion); the model's learned empty speech
  // token stands in for the features, which are then not read.
  bool speech = true;
  // Optional: the initial x_T (frames x rep_dim, normalised space) instead of seeded noise, so
  // tests can start C++ and Python from the same sample.
  const float* initial_noise = nullptr;
  // Optional, for retrieval (#32): the stream's cursor and this window's first frame in the
  // stream, so consecutive overlapping windows follow one piece of capture (exemplar_source.h).
  ExemplarCursor* cursor = nullptr;
  int64_t stream_frame = 0;
};

struct SamplerSettings {
  Sampler kind = Sampler::Ddim;
  // Respaced step count, 1..diffusion_steps (ddim and ddpm alike). Resolved: a caller that wants
  // "the model's default" asks resolve_sampler (sampler_resolve.h); the Generator refuses 0.
  int steps = 0;
  // omega: out = uncond + omega * (cond - uncond); 1 = no uncond pass. Resolved, as steps.
  float guidance = -1.0f;
  // fp32 (exact, parity with the PyTorch twin) or bf16 (bf16 weights and activations in the
  // matrix products, fp32 accumulation; needs AVX512_BF16). On a CPU without it bf16 falls
  // back to fp32 with a warning; GeneratorStats::precision says what ran.
  ops::Precision precision = ops::Precision::fp32;
  Uncond uncond = Uncond::Model;  // guidance's unconditional pass; Model = ModelConfig::uncond
  // Retrieval-augmented sampling (#32): how retrieved capture enters the chain and how strongly
  // (0..1; 0 runs exactly as Off). Not Off needs `exemplars` (borrowed; it outlives the calls).
  Retrieval retrieval = Retrieval::Off;
  float retrieval_strength = 0.0f;
  const ExemplarSource* exemplars = nullptr;
};

struct GeneratorOptions {
  int max_batch = 8;     // windows per generate() call the scratch is planned for
  int max_frames = 300;  // frames per window the scratch is planned for
};

struct GeneratorStats {
  int64_t forwards = 0;       // denoiser evaluations (a guided step of B windows counts 2B)
  double forward_seconds = 0;  // wall time spent inside the denoiser
  double gflop = 0;            // floating-point work done by the denoiser, in 1e9 operations
  std::string precision = "fp32";  // the arithmetic of the last generate() call
  int64_t retrievals = 0;          // windows that got an exemplar from SamplerSettings::exemplars
  double retrieval_cpu_seconds = 0;  // thread CPU time spent retrieving them (the live budget, #32)
};

class Generator {
 public:
  Generator(const Model& model, ThreadPool& pool, GeneratorOptions options = {});
  ~Generator();
  Generator(const Generator&) = delete;
  Generator& operator=(const Generator&) = delete;

  // Returns one frames x rep_dim row-major vector per request, de-normalised. Throws
  // InputError for bad requests (frames out of range, unknown style index). Requests larger
  // than the planned options re-plan the scratch (an allocation outside the steady state).
  std::vector<std::vector<float>> generate(std::span<const WindowRequest> requests, const SamplerSettings& settings);

  // Same, writing into caller-provided outputs (each frames x rep_dim): no allocation once
  // warmed up; this is what the steady state and the allocation test use.
  void generate_into(std::span<const WindowRequest> requests, const SamplerSettings& settings,
                     std::span<float* const> outputs);

  const GeneratorStats& stats() const;
  int rep_dim() const;
  // Whether this CPU runs SamplerSettings::precision `p` natively ("fp32" always).
  static bool supports_precision(const std::string& p);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace motus
