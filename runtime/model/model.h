// The immutable MMoFusion weights and hyperparameters, loaded from one safetensors file
// (layout and semantics: training/EXPORT.md). F32 tensors stay in the read-only mapping (no copy);
// F16-stored ones are widened to float32 once. Loading checks the format version, every config
// field and every tensor's dtype and shape, and refuses what it does not know.
#pragma once
#include "runtime/model/sampler_limits.h"
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "runtime/model/safetensors.h"
#include "runtime/model/sampler_options.h"

namespace motus {

inline constexpr int kModelFormatVersion = 1;

struct ModelConfig {
  int rep_dim = 0, audio_dim = 0, fps = 30, max_frames = 300;
  std::vector<int> column_part;
  std::vector<std::string> part_names;
  std::string features_version, skeleton_version, representation_version;
  int d_model = 0, ffn = 0, heads = 0, motion_layers = 0;
  int audio_width = 0, audio_ffn = 0, audio_heads = 0, audio_layers = 0;
  int out_layers = 0;
  std::vector<std::string> emotions, identities;
  int emotion_dim = 0, identity_dim = 0;
  float ln_eps = 1e-5f, rope_base = 10000.0f;
  int motion_rope_period = 0;  // motion-branch rotary period (0 = d_model); see ops::RotaryTable
  int diffusion_steps = 1000;
  double cosine_s = 0.008;
  // What the network outputs: x0 (MMoFusion), or v = sqrt(ab)·eps - sqrt(1-ab)·x0, from which the
  // sampler recovers x0 = sqrt(ab)·x_t - sqrt(1-ab)·v (training/EXPORT.md).
  bool predicts_v = false;
  // Guidance's unconditional pass drops the style only (Style, MMoFusion) or the speech as well
  // (Speech: the audio tokens become the learnt audio_empty vector). Never Model.
  Uncond uncond = Uncond::Style;
  float guidance = kFallbackGuidance;  // offline (render) guidance weight
  // The sampler defaults the file was chosen with ("0 = the model's default" everywhere: the
  // CLI, the C API, Python). Files from before these existed get the values the runtime used
  // then: DDIM 25 offline, 6 live, live guidance = guidance.
  int offline_steps = kFallbackOfflineSteps, live_steps = kFallbackLiveSteps;
  float live_guidance = -1.0f;  // < 0 in the file (or absent): the offline weight
  int default_steps(bool live) const { return live ? live_steps : offline_steps; }
  float default_guidance(bool live) const { return live && live_guidance >= 0.0f ? live_guidance : guidance; }
  // Retrieval-augmented sampling's defaults (#32): off in files without them.
  Retrieval retrieval = Retrieval::Off;
  float retrieval_strength = kFallbackRetrievalStrength;
  // The low-pass the runtime applies to this model's published motion by default, Hz; 0 = none
  // (runtime/stream/pose_smoother.h).
  float smooth_hz = 0.0f;
  // Live's own cutoff (< 0 in the file, or absent: smooth_hz). Live windows are joined by their
  // clamped context, not by offline's 30-frame cross-fades, so they may want another filter.
  float live_smooth_hz = -1.0f;
  float default_smooth(bool live) const { return live && live_smooth_hz >= 0.0f ? live_smooth_hz : smooth_hz; }
  // Taps of the detail path (0 = none): x0 = y + g(t) ⊙ (dwconv(x_t) − y), a per-column temporal
  // filter of the noisy input mixed into the output by gains from the time embedding, so detail
  // need not pass the d_model-wide trunk (training/EXPORT.md).
  int detail_taps = 0;
  int style_dim() const { return emotion_dim * identity_dim; }
  int n_parts() const { return static_cast<int>(part_names.size()); }
};

// Weight views. Linear: w is [out, in] (y = x w^T + b); b may be null.
struct LinearW {
  const float* w = nullptr;
  const float* b = nullptr;
  int out = 0, in = 0;
};
struct NormW {
  const float* g = nullptr;
  const float* b = nullptr;
};
struct AttentionW {
  LinearW q, k, v, o;
};
struct EncoderLayerW {
  AttentionW attn;
  NormW ln1, ln2;
  LinearW ff1, ff2;
};
struct ModelWeights {
  const float *motion_mean, *motion_std, *audio_mean, *audio_std;
  const float *emotion_emb, *identity_emb;  // [n_e, E_e], [n_i, E_i]
  LinearW style_to_motion, style_to_audio;
  LinearW time_mlp0, time_mlp2, time_to_audio;
  LinearW motion_x, motion_known, motion_mask;  // known / mask: no bias
  LinearW audio_in;
  const float* audio_empty = nullptr;  // [audio_width]
  std::vector<EncoderLayerW> motion_enc, audio_enc, out_enc;
  LinearW audio_to_motion;
  NormW fuse_ln_q, fuse_ln_kv, fuse_ln_ff;
  AttentionW fuse_attn;
  LinearW fuse_ff1, fuse_ff2;
  LinearW concat, out;
  // Detail path (config detail_taps > 0): depthwise conv [D, 1, taps] + bias [D], gain Linear d -> D.
  const float* detail_w = nullptr;
  const float* detail_b = nullptr;
  LinearW detail_gain;
};

class Graph;

// The shared, read-only half of a model: the file (memory-mapped), its config and weights, and
// the weights repacked for the kernels. Every stream on one Model uses the same packed weights
// (N streams cost one copy); per-stream state (arenas, the sampler's buffers) lives in each
// Generator.
class Model {
 public:
  static std::unique_ptr<Model> load(const std::string& path);
  ~Model();
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

  const ModelConfig& config() const { return config_; }
  const ModelWeights& weights() const { return weights_; }
  const std::string& path() const { return file_.path(); }
  const std::map<std::string, std::string>& metadata() const { return file_.metadata(); }
  size_t parameter_count() const { return params_; }
  // Multiply-add x 2 of one denoiser forward over one window of `frames` (matmuls + attention).
  double flops_per_forward(int frames) const;
  // The packed weights, built on the first call (thread-safe) and shared from then on. A cache
  // of the immutable weights, hence reachable from a const Model; Graph::prepare() is
  // thread-safe too.
  Graph& graph() const;

 private:
  explicit Model(SafetensorsFile file);
  SafetensorsFile file_;
  mutable std::once_flag graph_once_;
  mutable std::unique_ptr<Graph> graph_;
  ModelConfig config_;
  std::deque<std::vector<float>> f16_copies_;  // F16-stored tensors in float32; ModelWeights points in here
  ModelWeights weights_{};
  size_t params_ = 0;
};

}  // namespace motus
