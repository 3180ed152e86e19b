#include "runtime/model/model.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "runtime/contract.h"
#include "runtime/error.h"
#include "runtime/model/forward_plan.h"
#include "runtime/model/graph.h"
#include "runtime/motion/representation.h"
#include "runtime/motion/skeleton.h"

namespace motus {

namespace {

// Fields of motus.config this runtime knows; anything else means a newer exporter.
const std::set<std::string> kKnownFields = {
    "rep_dim", "column_part", "part_names", "audio_dim", "fps", "features_version", "skeleton_version",
    "representation_version", "max_frames", "d_model", "ffn", "heads", "motion_layers", "audio_width", "audio_ffn",
    "audio_heads", "audio_layers", "out_layers", "emotions", "identities", "emotion_dim", "identity_dim",
    "style_dropout", "dropout", "ln_eps", "rope_base", "diffusion_steps", "schedule", "cosine_s", "prediction",
    "guidance", "uncond", "smooth_hz", "live_smooth_hz", "detail_taps", "offline_steps", "live_steps", "live_guidance",
    "motion_rope_period", "retrieval", "retrieval_strength"};

// The train <-> runtime contract (runtime/contract.h): a model trained on other features, another
// motion representation or another skeleton would run and produce nonsense (or, with a wider
// audio_dim, read past the feature buffer), so it is refused by name.
void check_contract(const ModelConfig& c, const std::string& path) {
  auto refuse = [&](const std::string& field, const std::string& file, const std::string& runtime) {
    throw InputError(path, "motus.config " + field + " is " + file + ", this runtime needs " + runtime +
                               " (a model trained for another motus version; retrain or export again)");
  };
  if (c.features_version != std::to_string(kFeaturesVersion))
    refuse("features_version", "'" + c.features_version + "'", "'" + std::to_string(kFeaturesVersion) + "'");
  if (c.audio_dim != kFeatureDim) refuse("audio_dim", std::to_string(c.audio_dim), std::to_string(kFeatureDim));
  if (c.fps != kFeatureFps) refuse("fps", std::to_string(c.fps), std::to_string(kFeatureFps));
  if (c.representation_version != std::to_string(kRepresentationVersion))
    refuse("representation_version", "'" + c.representation_version + "'", "'" + std::to_string(kRepresentationVersion) + "'");
  if (c.rep_dim != kRepDim) refuse("rep_dim", std::to_string(c.rep_dim), std::to_string(kRepDim));
  const std::string skel = std::to_string(canonical_skeleton().version);
  if (c.skeleton_version != skel) refuse("skeleton_version", "'" + c.skeleton_version + "'", "'" + skel + "'");
}

ModelConfig parse_config(const std::string& path, const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, std::string("motus.config is not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw InputError(path, "motus.config is not a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!kKnownFields.count(it.key()))
      throw InputError(path, "motus.config has unknown field '" + it.key() + "' (exported by a newer motus?)");
  ModelConfig c;
  auto get = [&](const char* key, auto& out) {
    if (!j.contains(key)) throw InputError(path, std::string("motus.config is missing '") + key + "'");
    try {
      j.at(key).get_to(out);
    } catch (const nlohmann::json::exception&) {
      throw InputError(path, std::string("motus.config field '") + key + "' has the wrong type");
    }
  };
  get("rep_dim", c.rep_dim);
  get("column_part", c.column_part);
  get("part_names", c.part_names);
  get("audio_dim", c.audio_dim);
  get("fps", c.fps);
  get("features_version", c.features_version);
  get("skeleton_version", c.skeleton_version);
  get("representation_version", c.representation_version);
  get("max_frames", c.max_frames);
  get("d_model", c.d_model);
  get("ffn", c.ffn);
  get("heads", c.heads);
  get("motion_layers", c.motion_layers);
  get("audio_width", c.audio_width);
  get("audio_ffn", c.audio_ffn);
  get("audio_heads", c.audio_heads);
  get("audio_layers", c.audio_layers);
  get("out_layers", c.out_layers);
  get("emotions", c.emotions);
  get("identities", c.identities);
  get("emotion_dim", c.emotion_dim);
  get("identity_dim", c.identity_dim);
  get("ln_eps", c.ln_eps);
  get("rope_base", c.rope_base);
  get("diffusion_steps", c.diffusion_steps);
  get("cosine_s", c.cosine_s);
  get("guidance", c.guidance);
  std::string schedule, prediction;
  get("schedule", schedule);
  get("prediction", prediction);
  if (schedule != "cosine") throw InputError(path, "unsupported diffusion schedule '" + schedule + "' (only cosine)");
  if (prediction != "x0" && prediction != "v")
    throw InputError(path, "unsupported prediction '" + prediction + "' (x0 or v)");
  c.predicts_v = prediction == "v";
  if (j.contains("uncond")) {  // absent in files from before it existed: MMoFusion's style-only pass
    std::string u;
    get("uncond", u);
    if (u != "style" && u != "speech") throw InputError(path, "unsupported uncond '" + u + "' (style or speech)");
    c.uncond = parse_uncond(u, path);
  }
  // Sampler defaults (absent in files from before they existed: the runtime's old constants).
  for (auto [field, value] : {std::pair<const char*, int*>{"offline_steps", &c.offline_steps}, {"live_steps", &c.live_steps}})
    if (j.contains(field)) {
      get(field, *value);
      if (*value < kMinSteps || *value > kMaxSteps)
        throw InputError(path, std::string("motus.config '") + field + "' = " + std::to_string(*value) + " is outside " +
                                   std::to_string(kMinSteps) + ".." + std::to_string(kMaxSteps));
    }
  if (j.contains("live_guidance")) {
    get("live_guidance", c.live_guidance);
    if (!std::isfinite(c.live_guidance) || c.live_guidance > kMaxGuidance)
      throw InputError(path, "motus.config 'live_guidance' = " + std::to_string(c.live_guidance) + " is outside 0.." +
                                 std::to_string(static_cast<int>(kMaxGuidance)));
  }
  if (j.contains("retrieval")) {  // absent in files from before it existed: off
    std::string r;
    get("retrieval", r);
    c.retrieval = parse_retrieval(r, path + ": motus.config 'retrieval'");
  }
  if (j.contains("retrieval_strength")) {
    get("retrieval_strength", c.retrieval_strength);
    if (!(c.retrieval_strength > 0.0f && c.retrieval_strength <= kMaxRetrievalStrength))
      throw InputError(path, "motus.config 'retrieval_strength' = " + std::to_string(c.retrieval_strength) +
                                 " is outside (0, 1]");
  }
  if (j.contains("smooth_hz")) {  // absent in files from before it existed: no smoothing
    get("smooth_hz", c.smooth_hz);
    if (!std::isfinite(c.smooth_hz) || c.smooth_hz < 0.0f || c.smooth_hz >= c.fps / 2.0)
      throw InputError(path, "motus.config 'smooth_hz' = " + std::to_string(c.smooth_hz) +
                                 " is outside [0, fps/2)");
  }
  if (j.contains("live_smooth_hz")) {  // absent (or < 0): live smooths at smooth_hz
    get("live_smooth_hz", c.live_smooth_hz);
    if (!std::isfinite(c.live_smooth_hz) || c.live_smooth_hz >= c.fps / 2.0)
      throw InputError(path, "motus.config 'live_smooth_hz' = " + std::to_string(c.live_smooth_hz) +
                                 " is outside [0, fps/2) (or < 0 for smooth_hz)");
  }
  if (j.contains("detail_taps")) {  // absent in files from before it existed: no detail path
    get("detail_taps", c.detail_taps);
    if (c.detail_taps != 0 && (c.detail_taps < 3 || c.detail_taps > 31 || c.detail_taps % 2 == 0))
      throw InputError(path, "motus.config 'detail_taps' = " + std::to_string(c.detail_taps) +
                                 " is not 0 or an odd number in 3..31");
    if (c.detail_taps && c.predicts_v) throw InputError(path, "motus.config: detail_taps needs prediction x0");
  }
  if (j.contains("motion_rope_period")) {  // absent in files from before it existed: the plain rotary
    get("motion_rope_period", c.motion_rope_period);
    if (c.motion_rope_period < 0 || c.motion_rope_period % 2 ||
        (c.motion_rope_period && c.d_model % c.motion_rope_period))
      throw InputError(path, "motus.config 'motion_rope_period' = " + std::to_string(c.motion_rope_period) +
                                 " is not 0 or an even divisor of d_model");
  }
  auto positive = [&](const char* name, int v, int max) {
    if (v <= 0 || v > max)
      throw InputError(path, std::string("motus.config '") + name + "' = " + std::to_string(v) + " is out of range");
  };
  positive("rep_dim", c.rep_dim, 1 << 16);
  positive("audio_dim", c.audio_dim, 1 << 16);
  positive("d_model", c.d_model, 1 << 14);
  positive("ffn", c.ffn, 1 << 16);
  positive("heads", c.heads, 256);
  positive("audio_width", c.audio_width, 1 << 14);
  positive("audio_ffn", c.audio_ffn, 1 << 16);
  positive("audio_heads", c.audio_heads, 256);
  positive("max_frames", c.max_frames, 1 << 16);
  positive("diffusion_steps", c.diffusion_steps, 100000);
  positive("emotion_dim", c.emotion_dim, 4096);
  positive("identity_dim", c.identity_dim, 4096);
  if (c.motion_layers < 0 || c.audio_layers < 0 || c.out_layers < 0 || c.motion_layers > 256 ||
      c.audio_layers > 256 || c.out_layers > 256)
    throw InputError(path, "motus.config layer counts out of range");
  if (c.d_model % c.heads || c.audio_width % c.audio_heads || c.d_model % 2 || c.audio_width % 2)
    throw InputError(path, "motus.config widths must be even and divisible by their head counts");
  if (static_cast<int>(c.column_part.size()) != c.rep_dim)
    throw InputError(path, "motus.config column_part has " + std::to_string(c.column_part.size()) +
                               " entries, rep_dim is " + std::to_string(c.rep_dim));
  for (int p : c.column_part)
    if (p < 0 || p >= c.n_parts()) throw InputError(path, "motus.config column_part names a part outside part_names");
  if (c.emotions.empty() || c.identities.empty()) throw InputError(path, "motus.config has empty style tables");
  if (!(c.ln_eps > 0) || !(c.rope_base > 1) || !(c.cosine_s >= 0))
    throw InputError(path, "motus.config numeric constants out of range");
  check_contract(c, path);
  return c;
}

}  // namespace

Model::Model(SafetensorsFile file) : file_(std::move(file)) {}
Model::~Model() = default;

Graph& Model::graph() const {
  std::call_once(graph_once_, [this] { graph_ = std::make_unique<Graph>(*this); });
  return *graph_;
}

std::unique_ptr<Model> Model::load(const std::string& path) {
  auto f = SafetensorsFile::open(path);
  auto it = f.metadata().find("motus.format_version");
  if (it == f.metadata().end()) throw InputError(path, "not a motus model (no motus.format_version metadata)");
  if (it->second != std::to_string(kModelFormatVersion))
    throw InputError(path, "model format version " + it->second + ", this runtime reads " +
                               std::to_string(kModelFormatVersion));
  auto cit = f.metadata().find("motus.config");
  if (cit == f.metadata().end()) throw InputError(path, "model has no motus.config metadata");

  std::unique_ptr<Model> m(new Model(std::move(f)));
  ModelConfig& c = m->config_ = parse_config(path, cit->second);
  const SafetensorsFile& st = m->file_;
  std::set<std::string> used;
  auto T = [&](const std::string& name, std::vector<int64_t> shape) {
    used.insert(name);
    const float* p = st.has(name) && st.get(name).dtype == DType::F16
                         ? m->f16_copies_.emplace_back(st.f16_as_f32(name, shape)).data()
                         : st.f32(name, shape);
    m->params_ += st.get(name).numel();
    return p;
  };
  auto lin = [&](const std::string& name, int out, int in, bool bias = true) {
    LinearW l;
    l.w = T(name + ".weight", {out, in});
    l.b = bias ? T(name + ".bias", {out}) : nullptr;
    l.out = out;
    l.in = in;
    return l;
  };
  auto norm = [&](const std::string& name, int w) { return NormW{T(name + ".weight", {w}), T(name + ".bias", {w})}; };
  auto attn = [&](const std::string& name, int w) {
    return AttentionW{lin(name + ".q", w, w), lin(name + ".k", w, w), lin(name + ".v", w, w), lin(name + ".o", w, w)};
  };
  auto layers = [&](const std::string& name, int n, int w, int ffn) {
    std::vector<EncoderLayerW> v;
    for (int i = 0; i < n; ++i) {
      const std::string p = name + ".layers." + std::to_string(i);
      v.push_back({attn(p + ".attn", w), norm(p + ".ln1", w), norm(p + ".ln2", w), lin(p + ".ff1", ffn, w),
                   lin(p + ".ff2", w, ffn)});
    }
    return v;
  };
  const int d = c.d_model, a = c.audio_width, D = c.rep_dim, A = c.audio_dim, P = c.n_parts(), S = c.style_dim();
  const int ne = static_cast<int>(c.emotions.size()), ni = static_cast<int>(c.identities.size());
  ModelWeights& w = m->weights_;
  w.motion_mean = T("norm.motion_mean", {D});
  w.motion_std = T("norm.motion_std", {D});
  w.audio_mean = T("norm.audio_mean", {A});
  w.audio_std = T("norm.audio_std", {A});
  for (int i = 0; i < D; ++i)
    if (!(w.motion_std[i] > 0)) throw InputError(path, "norm.motion_std has a non-positive entry");
  for (int i = 0; i < A; ++i)
    if (!(w.audio_std[i] > 0)) throw InputError(path, "norm.audio_std has a non-positive entry");
  T("schedule.alphas_cumprod", {c.diffusion_steps});  // recomputed in double by the sampler
  w.emotion_emb = T("style.emotion.weight", {ne, c.emotion_dim});
  w.identity_emb = T("style.identity.weight", {ni, c.identity_dim});
  w.style_to_motion = lin("style.to_motion", d, S);
  w.style_to_audio = lin("style.to_audio", a, S);
  w.time_mlp0 = lin("time.mlp.0", d, d);
  w.time_mlp2 = lin("time.mlp.2", d, d);
  w.time_to_audio = lin("time.to_audio", a, d);
  w.motion_x = lin("motion_in.x", d, D);
  w.motion_known = lin("motion_in.known", d, D, false);
  w.motion_mask = lin("motion_in.mask", d, P, false);
  T("motion_in.empty", {P, d});  // training-time visibility only (EXPORT.md step 4)
  w.audio_in = lin("audio_in", a, A);
  w.audio_empty = T("audio_empty", {a});  // stands in for dropped speech (guidance with uncond "speech")
  w.motion_enc = layers("motion_enc", c.motion_layers, d, c.ffn);
  w.audio_enc = layers("audio_enc", c.audio_layers, a, c.audio_ffn);
  w.audio_to_motion = lin("audio_to_motion", d, a);
  w.fuse_ln_q = norm("fuse.ln_q", d);
  w.fuse_ln_kv = norm("fuse.ln_kv", d);
  w.fuse_ln_ff = norm("fuse.ln_ff", d);
  w.fuse_attn = attn("fuse.attn", d);
  w.fuse_ff1 = lin("fuse.ff1", c.ffn, d);
  w.fuse_ff2 = lin("fuse.ff2", d, c.ffn);
  w.concat = lin("concat", d, 3 * d);
  w.out_enc = layers("out_enc", c.out_layers, d, c.ffn);
  w.out = lin("out", D, d);
  if (c.detail_taps) {
    w.detail_w = T("detail_conv.weight", {D, 1, c.detail_taps});
    w.detail_b = T("detail_conv.bias", {D});
    w.detail_gain = lin("detail_gain", D, d);
  }
  for (auto& [name, t] : st.tensors())
    if (!used.count(name)) throw InputError(path, "unexpected tensor '" + name + "' (model layout mismatch)");
  return m;
}

double Model::flops_per_forward(int frames) const { return forward_flops(config_, 1, frames); }

}  // namespace motus
