#include "runtime/model/graph.h"

#include <algorithm>
#include <cstring>

#include "runtime/error.h"
#include "runtime/model/kernel_table.h"

namespace motus {

using namespace ops;

namespace {

void lin(OpContext& ctx, const PackedLinear& l, const float* x, int M, float* y, Precision p = Precision::fp32,
         const float* residual = nullptr, Epilogue ep = Epilogue::none) {
  linear(ctx, l, x, M, l.in, y, l.out, residual, l.out, ep, p);
}

size_t mha_floats(int B, int Lq, int Lk, int width) {
  return Arena::round_up(sizeof(float) * B * Lq * width) * 2 + Arena::round_up(sizeof(float) * B * Lk * width) * 2;
}

PackedLinear pack(const LinearW& l) { return PackedLinear{l}; }

Graph::Layer pack_layer(const EncoderLayerW& l) {
  return {PackedLinear{l.attn.q, l.attn.k, l.attn.v}, pack(l.attn.o), pack(l.ff1), pack(l.ff2), l.ln1, l.ln2};
}

}  // namespace

template <class F>
void Graph::each_linear(F&& f) {
  Packed& k = pk_;
  for (PackedLinear* l : {&k.style_to_motion, &k.style_to_audio, &k.time_mlp0, &k.time_mlp2, &k.time_to_audio,
                          &k.motion_x, &k.motion_known, &k.motion_mask, &k.audio_in, &k.audio_to_motion, &k.fuse_q,
                          &k.fuse_kv, &k.fuse_o, &k.fuse_ff1, &k.fuse_ff2, &k.concat, &k.out})
    f(*l);
  for (auto* v : {&k.motion_enc, &k.audio_enc, &k.out_enc})
    for (Layer& l : *v)
      for (PackedLinear* p : {&l.qkv, &l.o, &l.ff1, &l.ff2}) f(*p);
}

Graph::Graph(const Model& model)
    : model_(model),
      rot_motion_(model.config().max_frames * 2 + 2, model.config().d_model, model.config().rope_base,
                  model.config().motion_rope_period),
      rot_audio_(model.config().max_frames * 2 + 2, model.config().audio_width, model.config().rope_base) {
  init_blas();
  const ModelWeights& W = model.weights();
  Packed& k = pk_;
  k.style_to_motion = pack(W.style_to_motion);
  k.style_to_audio = pack(W.style_to_audio);
  k.time_mlp0 = pack(W.time_mlp0);
  k.time_mlp2 = pack(W.time_mlp2);
  k.time_to_audio = pack(W.time_to_audio);
  k.motion_x = pack(W.motion_x);
  k.motion_known = pack(W.motion_known);
  k.motion_mask = pack(W.motion_mask);
  k.audio_in = pack(W.audio_in);
  k.audio_to_motion = pack(W.audio_to_motion);
  k.fuse_q = pack(W.fuse_attn.q);
  k.fuse_kv = PackedLinear{W.fuse_attn.k, W.fuse_attn.v};
  k.fuse_o = pack(W.fuse_attn.o);
  k.fuse_ff1 = pack(W.fuse_ff1);
  k.fuse_ff2 = pack(W.fuse_ff2);
  k.concat = pack(W.concat);
  k.out = pack(W.out);
  for (const auto& l : W.motion_enc) k.motion_enc.push_back(pack_layer(l));
  for (const auto& l : W.audio_enc) k.audio_enc.push_back(pack_layer(l));
  for (const auto& l : W.out_enc) k.out_enc.push_back(pack_layer(l));
  each_linear([&](PackedLinear& l) { max_in_ = std::max(max_in_, l.in); });
}

bool Graph::supports(Precision p) { return p == Precision::fp32 || kernels().gemm_bf16_rows != nullptr; }

void Graph::prepare(Precision p) {
  if (p == Precision::fp32) return;
  if (!supports(p))
    throw InputError("--precision bf16", "this CPU has no AVX512_BF16 (" + cpu_isa_summary() + "); use fp32");
  std::lock_guard<std::mutex> lock(prepare_mu_);
  if (bf16_packed_) return;
  each_linear([](PackedLinear& l) { l.pack_bf16(); });
  bf16_packed_ = true;
}

long Graph::worker_scratch_floats(int frames) const {
  return std::max(attention_scratch_floats(frames + 3, frames + 3), linear_scratch_floats(max_in_)) + 16;
}

void Graph::encoder(const std::vector<Layer>& layers, float* x, int B, int L, int w, int heads, Arena& arena,
                    OpContext& ctx, Precision p) const {
  const float eps = model_.config().ln_eps;
  const long n = static_cast<long>(B) * L;
  const size_t mark = arena.mark();
  float* tmp = arena.alloc<float>(n * w);
  float* hid = arena.alloc<float>(n * (layers.empty() ? 1 : layers[0].ff1.out));
  float* qkv = arena.alloc<float>(n * 3 * w);
  float* a = arena.alloc<float>(n * w);
  for (const Layer& l : layers) {
    // Post-norm: x = LN1(x + MHA(x, x)); x = LN2(x + ff2(gelu(ff1(x)))); residuals added in
    // the projections' epilogues, GELU in ff1's.
    lin(ctx, l.qkv, x, n, qkv, p);
    attention(ctx, B, heads, w / heads, qkv, L, 3 * w, qkv + w, qkv + 2 * w, L, 3 * w, 3 * w, a, w);
    lin(ctx, l.o, a, n, tmp, p, x);
    layer_norm(ctx, tmp, n, w, l.ln1.g, l.ln1.b, eps, x);
    lin(ctx, l.ff1, x, n, hid, p, nullptr, Epilogue::gelu);
    lin(ctx, l.ff2, hid, n, tmp, p, x);
    layer_norm(ctx, tmp, n, w, l.ln2.g, l.ln2.b, eps, x);
  }
  arena.rewind(mark);
}

size_t Graph::scratch_bytes(int B, int T) const {
  const ModelConfig& c = model_.config();
  const size_t d = c.d_model, a = c.audio_width, D = c.rep_dim, L = T + 2, L3 = T + 3;
  auto f = [](size_t n) { return Arena::round_up(n * sizeof(float)); };
  size_t s = 0;
  s += f(B * c.style_dim()) + f(B * d) * 3 + f(B * a) * 2;  // style matrix, tokens, time
  if (c.detail_taps) s += f(c.rep_dim) + f(T * c.rep_dim) + f(c.rep_dim * c.detail_taps);  // detail gains, conv, taps
  s += f(B * L * d) * 2 + f(B * L * a);                     // xm, xa (width d), audio branch
  s += f(B * L * d) * 2;                                    // ln_q, ln_kv
  s += f(B * L * d) + f(B * L * c.ffn);                     // fused, fuse FFN
  s += f(B * T * 3 * d) + f(B * L3 * d);                    // concat input, output tokens
  s += f(B * T * D) + f(B * T * c.n_parts());               // known read-in
  s += Arena::round_up(B * sizeof(int)) * 2;                // the audio branch's unique sequences
  // The deepest nested scope: an encoder (tmp + hidden) plus its attention.
  const size_t enc_d = f(B * L3 * d) + f(B * L3 * std::max(c.ffn, 1)) + mha_floats(B, L3, L3, d);
  const size_t enc_a = f(B * L * a) + f(B * L * c.audio_ffn) + mha_floats(B, L, L, a);
  s += std::max({enc_d, enc_a, mha_floats(B, L, L, d)});
  return s + 1024;
}

// The network as named stages (MMoFusion's fused denoiser): style and time tokens, the motion
// and audio branches (each its own encoder), the shared cross-attention stage, and the output
// stage. Every buffer comes from the caller's arena, in this order; forward() rewinds it.
struct Graph::Shape {
  int B, T, L, d, a, D;
};

void Graph::style_tokens(const ForwardInputs& in, const Shape& s, Arena& arena, OpContext& ctx, float*& zs_m,
                         float*& zs_a) const {
  // The style matrix (identity x emotion outer product, times keep) and its two tokens.
  const ModelConfig& c = model_.config();
  const ModelWeights& W = model_.weights();
  float* m = arena.alloc<float>(static_cast<size_t>(s.B) * c.style_dim());
  style_matrix(W.identity_emb, c.identity_dim, in.identity, W.emotion_emb, c.emotion_dim, in.emotion, in.keep, s.B, m);
  zs_m = arena.alloc<float>(static_cast<size_t>(s.B) * s.d);
  zs_a = arena.alloc<float>(static_cast<size_t>(s.B) * s.a);
  lin(ctx, pk_.style_to_motion, m, s.B, zs_m);
  lin(ctx, pk_.style_to_audio, m, s.B, zs_a);
}

void Graph::time_tokens(const ForwardInputs& in, const Shape& s, Arena& arena, OpContext& ctx, float*& zt_m,
                        float*& zt_a) const {
  // Time token: mlp.2(silu(mlp.0(pe(t)))), pe interleaved sin/cos.
  const int B = s.B, d = s.d;
  float* pe = arena.alloc<float>(static_cast<size_t>(B) * d);
  zt_m = arena.alloc<float>(static_cast<size_t>(B) * d);
  zt_a = arena.alloc<float>(static_cast<size_t>(B) * s.a);
  timestep_embedding(in.t, B, d, pe);
  lin(ctx, pk_.time_mlp0, pe, B, zt_m);
  silu(zt_m, static_cast<long>(B) * d);
  std::memcpy(pe, zt_m, sizeof(float) * B * d);
  lin(ctx, pk_.time_mlp2, pe, B, zt_m);
  lin(ctx, pk_.time_to_audio, zt_m, B, zt_a);
}

float* Graph::motion_branch(const ForwardInputs& in, const Shape& s, const float* zs_m, const float* zt_m, Arena& arena,
                            OpContext& ctx, Precision p, Precision io_p) const {
  // Tokens [zs_m, h_0..h_{T-1}, zt_m], through the motion encoder.
  const ModelConfig& c = model_.config();
  const int B = s.B, T = s.T, L = s.L, d = s.d, D = s.D, P = c.n_parts();
  float* xm = arena.alloc<float>(static_cast<size_t>(B) * L * d);
  for (int b = 0; b < B; ++b) {
    float* tok = xm + static_cast<long>(b) * L * d;
    const float* xt = in.x_t + static_cast<long>(b) * T * D;
    linear(ctx, pk_.motion_x, xt, T, D, tok + d, d, nullptr, 0, Epilogue::none, io_p);
    std::memcpy(tok, zs_m + static_cast<long>(b) * d, sizeof(float) * d);
    std::memcpy(tok + static_cast<long>(L - 1) * d, zt_m + static_cast<long>(b) * d, sizeof(float) * d);
  }
  if (in.known) {
    // h += known.weight (known ⊙ Kc) + mask.weight K, Kc the part flags K spread to columns.
    const size_t km = arena.mark();
    float* kc = arena.alloc<float>(static_cast<size_t>(B) * T * D);
    const float* kp = in.known_part;
    const int* col_part = c.column_part.data();
    for (long r = 0; r < static_cast<long>(B) * T; ++r)
      for (int j = 0; j < D; ++j) kc[r * D + j] = in.known[r * D + j] * kp[r * P + col_part[j]];
    for (int b = 0; b < B; ++b) {
      float* tok = xm + static_cast<long>(b) * L * d + d;
      linear(ctx, pk_.motion_known, kc + static_cast<long>(b) * T * D, T, D, tok, d, tok, d, Epilogue::none, p);
      linear(ctx, pk_.motion_mask, kp + static_cast<long>(b) * T * P, T, P, tok, d, tok, d);
    }
    arena.rewind(km);
  }
  rotary(ctx, rot_motion_, xm, B, L, d);
  encoder(pk_.motion_enc, xm, B, L, d, c.heads, arena, ctx, p);
  return xm;
}

float* Graph::audio_branch(const ForwardInputs& in, const Shape& s, const float* zs_a, const float* zt_a, Arena& arena,
                           OpContext& ctx, Precision p) const {
  // Tokens [zs_a, audio_in(s), zt_a] at width a, through the audio encoder, then up to width d.
  const ModelConfig& c = model_.config();
  const ModelWeights& W = model_.weights();
  const int B = s.B, T = s.T, L = s.L, a = s.a, d = s.d;
  // Sequences with no speech and no style (guidance's unconditional half when it drops the
  // speech) at the same step have the same tokens: the branch runs once for each such group and
  // the result is copied. Offline batches of 4 guided windows run 5 audio sequences instead of 8.
  int* slot = arena.alloc<int>(static_cast<size_t>(B));
  int* first = arena.alloc<int>(static_cast<size_t>(B));
  const auto blank = [&](int b) { return in.audio_present && in.audio_present[b] == 0.0f && in.keep[b] == 0.0f; };
  const int U = unique_rows(B, slot, first, [&](int b, int f) { return blank(b) && blank(f) && in.t[f] == in.t[b]; });
  float* xa_small = arena.alloc<float>(static_cast<size_t>(B) * L * a);
  for (int u = 0; u < U; ++u) {
    const int b = first[u];
    float* tok = xa_small + static_cast<long>(u) * L * a;
    if (in.audio_present && in.audio_present[b] == 0.0f) {
      for (int f = 0; f < T; ++f) std::memcpy(tok + static_cast<long>(1 + f) * a, W.audio_empty, sizeof(float) * a);
    } else {
      linear(ctx, pk_.audio_in, in.audio + static_cast<long>(b) * T * c.audio_dim, T, c.audio_dim, tok + a, a, nullptr,
             0, Epilogue::none, p);
    }
    std::memcpy(tok, zs_a + static_cast<long>(b) * a, sizeof(float) * a);
    std::memcpy(tok + static_cast<long>(L - 1) * a, zt_a + static_cast<long>(b) * a, sizeof(float) * a);
  }
  rotary(ctx, rot_audio_, xa_small, U, L, a);
  encoder(pk_.audio_enc, xa_small, U, L, a, c.audio_heads, arena, ctx, p);
  float* xa = arena.alloc<float>(static_cast<size_t>(B) * L * d);
  lin(ctx, pk_.audio_to_motion, xa_small, U * L, xa, p);
  spread_rows(xa, slot, B, static_cast<size_t>(L) * d);
  return xa;
}

float* Graph::fuse(const Shape& s, float* xm, const float* xa, Arena& arena, OpContext& ctx, Precision p) const {
  // Shared stage: Fz = MHA(ln_q(X), ln_kv(S)); Fz += ff2(gelu(ff1(ln_ff(Fz)))).
  const ModelConfig& c = model_.config();
  const ModelWeights& W = model_.weights();
  const int B = s.B, L = s.L, d = s.d;
  const long nL = static_cast<long>(B) * L;
  float* lq = arena.alloc<float>(nL * d);
  float* lkv = arena.alloc<float>(nL * d);
  float* fz = arena.alloc<float>(nL * d);
  float* hid = arena.alloc<float>(nL * c.ffn);
  layer_norm(ctx, xm, nL, d, W.fuse_ln_q.g, W.fuse_ln_q.b, c.ln_eps, lq);
  layer_norm(ctx, xa, nL, d, W.fuse_ln_kv.g, W.fuse_ln_kv.b, c.ln_eps, lkv);
  {
    const size_t am = arena.mark();
    float* q = arena.alloc<float>(nL * d);
    float* kv = arena.alloc<float>(nL * 2 * d);
    float* att = lq;  // ln_q(X) is dead once q is projected
    lin(ctx, pk_.fuse_q, lq, nL, q, p);
    lin(ctx, pk_.fuse_kv, lkv, nL, kv, p);
    attention(ctx, B, c.heads, d / c.heads, q, L, d, kv, kv + d, L, 2 * d, 2 * d, att, d);
    lin(ctx, pk_.fuse_o, att, nL, fz, p);
    arena.rewind(am);
  }
  layer_norm(ctx, fz, nL, d, W.fuse_ln_ff.g, W.fuse_ln_ff.b, c.ln_eps, lq);
  lin(ctx, pk_.fuse_ff1, lq, nL, hid, p, nullptr, Epilogue::gelu);
  lin(ctx, pk_.fuse_ff2, hid, nL, fz, p, fz);
  return fz;
}

void Graph::output_stage(const Shape& s, const float* xm, const float* xa, const float* fz, float* out, Arena& arena,
                         OpContext& ctx, Precision p, Precision io_p) const {
  // Tokens [S0+S_{T+1}, X0+X_{T+1}, F0+F_{T+1}, concat([X, S, F] frames)], through the output
  // encoder, then the frames' tokens out to the representation.
  const ModelConfig& c = model_.config();
  const int B = s.B, T = s.T, L = s.L, d = s.d, D = s.D, L3 = T + 3;
  float* cat = arena.alloc<float>(static_cast<size_t>(B) * T * 3 * d);
  float* y = arena.alloc<float>(static_cast<size_t>(B) * L3 * d);
  for (int b = 0; b < B; ++b) {
    const float* X = xm + static_cast<long>(b) * L * d;
    const float* Sa = xa + static_cast<long>(b) * L * d;
    const float* F = fz + static_cast<long>(b) * L * d;
    float* yb = y + static_cast<long>(b) * L3 * d;
    for (int j = 0; j < d; ++j) {
      yb[j] = Sa[j] + Sa[static_cast<long>(L - 1) * d + j];
      yb[d + j] = X[j] + X[static_cast<long>(L - 1) * d + j];
      yb[2 * d + j] = F[j] + F[static_cast<long>(L - 1) * d + j];
    }
    for (int i = 0; i < T; ++i) {
      float* row = cat + (static_cast<long>(b) * T + i) * 3 * d;
      std::memcpy(row, X + static_cast<long>(i + 1) * d, sizeof(float) * d);
      std::memcpy(row + d, Sa + static_cast<long>(i + 1) * d, sizeof(float) * d);
      std::memcpy(row + 2 * d, F + static_cast<long>(i + 1) * d, sizeof(float) * d);
    }
    linear(ctx, pk_.concat, cat + static_cast<long>(b) * T * 3 * d, T, 3 * d, yb + 3 * d, d, nullptr, 0, Epilogue::none, p);
  }
  encoder(pk_.out_enc, y, B, L3, d, c.heads, arena, ctx, p);
  for (int b = 0; b < B; ++b)
    linear(ctx, pk_.out, y + (static_cast<long>(b) * L3 + 3) * d, T, d, out + static_cast<long>(b) * T * D, D, nullptr, 0,
           Epilogue::none, io_p);
}

void Graph::forward(const ForwardInputs& in, float* out, Arena& arena, OpContext& ctx, Precision p) const {
  // The projections in and out of the motion representation stay fp32 in every precision: x_t
  // in and x0 out are what the sampler integrates, and they are a small share of the work
  // (measured: halves the bf16-vs-fp32 joint angle difference of sampled motion).
  const Precision io_p = Precision::fp32;
  const ModelConfig& c = model_.config();
  const Shape s{in.batch, in.frames, in.frames + 2, c.d_model, c.audio_width, c.rep_dim};
  if (s.T < 1 || s.L > rot_motion_.max_len) throw InputError("", "window of " + std::to_string(s.T) + " frames is too long");
  const size_t mark = arena.mark();
  float *zs_m, *zs_a, *zt_m, *zt_a;
  style_tokens(in, s, arena, ctx, zs_m, zs_a);
  time_tokens(in, s, arena, ctx, zt_m, zt_a);
  float* xm = motion_branch(in, s, zs_m, zt_m, arena, ctx, p, io_p);
  const float* xa = audio_branch(in, s, zs_a, zt_a, arena, ctx, p);
  const float* fz = fuse(s, xm, xa, arena, ctx, p);
  output_stage(s, xm, xa, fz, out, arena, ctx, p, io_p);
  if (c.detail_taps) detail(in, zt_m, out, arena);
  arena.rewind(mark);
}

void Graph::detail(const ForwardInputs& in, const float* te, float* out, Arena& arena) const {
  // out += g * (conv(x_t) - out), g = detail_gain(te) per window: a learnt, step-dependent blend
  // towards a short convolution of the noisy input.
  const ModelConfig& c = model_.config();
  const ModelWeights& W = model_.weights();
  const int B = in.batch, T = in.frames, D = c.rep_dim, d = c.d_model;
  float* g = arena.alloc<float>(static_cast<size_t>(D));
  float* conv = arena.alloc<float>(static_cast<size_t>(T) * D);
  for (int b = 0; b < B; ++b) {
    linear_row(W.detail_gain.w, W.detail_gain.b, D, d, te + static_cast<long>(b) * d, g);
    conv_time(in.x_t + static_cast<long>(b) * T * D, T, D, W.detail_w, W.detail_b, c.detail_taps, conv, arena);
    lerp_rows(out + static_cast<long>(b) * T * D, conv, g, T, D);
  }
}

}  // namespace motus
