"""MMoFusion denoiser D(x_t, t, speech, style, known) -> x0, the PyTorch twin of the C++ graph.

Every operation here is spelled out in training/EXPORT.md for the C++ port; keep the two in step.
Layers are written by hand (not nn.TransformerEncoderLayer) so that their maths is exactly what
the document says: post-norm, exact (erf) GELU, LayerNorm eps from the config, 1/sqrt(head_dim).
"""
from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .config import MotusConfig


def rotary(x: torch.Tensor, base: float, period: int = 0) -> torch.Tensor:
    """Rotate feature pairs (2i, 2i+1) of token p by p * base^(-2i/P): positions on the features.
    P = period (0: the width d); with P < d the frequencies repeat every P features."""
    _, length, dim = x.shape
    p = period or dim
    inv = base ** (-(torch.arange(0, dim, 2, dtype=torch.float32, device=x.device) % p) / p)
    ang = torch.arange(length, dtype=torch.float32, device=x.device)[:, None] * inv[None, :]
    cos, sin = ang.cos().to(x.dtype), ang.sin().to(x.dtype)
    xe, xo = x[..., 0::2], x[..., 1::2]
    out = torch.empty_like(x)
    out[..., 0::2] = xe * cos - xo * sin
    out[..., 1::2] = xe * sin + xo * cos
    return out


def timestep_sinusoid(t: torch.Tensor, dim: int) -> torch.Tensor:
    """pe[2i] = sin(t w_i), pe[2i+1] = cos(t w_i), w_i = 10000^(-2i/dim); t is the 0..999 step index."""
    w = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32, device=t.device) * (-math.log(10000.0) / dim))
    ang = t.float()[:, None] * w[None, :]
    pe = torch.empty(t.shape[0], dim, device=t.device)
    pe[:, 0::2] = ang.sin()
    pe[:, 1::2] = ang.cos()
    return pe


class Attention(nn.Module):
    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.q, self.k, self.v, self.o = (nn.Linear(dim, dim) for _ in range(4))

    def forward(self, xq: torch.Tensor, xkv: torch.Tensor, dropout: float) -> torch.Tensor:
        b, lq, d = xq.shape
        lk = xkv.shape[1]
        h, hd = self.heads, d // self.heads
        q = self.q(xq).view(b, lq, h, hd).transpose(1, 2)
        k = self.k(xkv).view(b, lk, h, hd).transpose(1, 2)
        v = self.v(xkv).view(b, lk, h, hd).transpose(1, 2)
        a = F.scaled_dot_product_attention(q, k, v, dropout_p=dropout)  # softmax(q k^T / sqrt(hd)) v
        return self.o(a.transpose(1, 2).reshape(b, lq, d))


class EncoderLayer(nn.Module):
    """Post-norm Transformer encoder layer: x = LN1(x + SA(x)); x = LN2(x + W2 gelu(W1 x))."""

    def __init__(self, dim: int, heads: int, ffn: int, dropout: float, eps: float):
        super().__init__()
        self.attn = Attention(dim, heads)
        self.ln1 = nn.LayerNorm(dim, eps=eps)
        self.ff1 = nn.Linear(dim, ffn)
        self.ff2 = nn.Linear(ffn, dim)
        self.ln2 = nn.LayerNorm(dim, eps=eps)
        self.p = dropout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        p = self.p if self.training else 0.0
        x = self.ln1(x + F.dropout(self.attn(x, x, p), p, self.training))
        f = self.ff2(F.dropout(F.gelu(self.ff1(x)), p, self.training))
        return self.ln2(x + F.dropout(f, p, self.training))


class Encoder(nn.Module):
    def __init__(self, n: int, dim: int, heads: int, ffn: int, dropout: float, eps: float):
        super().__init__()
        self.layers = nn.ModuleList(EncoderLayer(dim, heads, ffn, dropout, eps) for _ in range(n))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:  # in sequence: each layer consumes the previous one's output
            x = layer(x)
        return x


class Fuse(nn.Module):
    """Shared stage: f = CA(LN_q(motion), LN_kv(audio)); f = f + W2 gelu(W1 LN_ff(f))."""

    def __init__(self, dim: int, heads: int, ffn: int, dropout: float, eps: float):
        super().__init__()
        self.ln_q = nn.LayerNorm(dim, eps=eps)
        self.ln_kv = nn.LayerNorm(dim, eps=eps)
        self.attn = Attention(dim, heads)
        self.ln_ff = nn.LayerNorm(dim, eps=eps)
        self.ff1 = nn.Linear(dim, ffn)
        self.ff2 = nn.Linear(ffn, dim)
        self.p = dropout

    def forward(self, xm: torch.Tensor, xa: torch.Tensor) -> torch.Tensor:
        p = self.p if self.training else 0.0
        f = self.attn(self.ln_q(xm), self.ln_kv(xa), p)
        return f + F.dropout(self.ff2(F.dropout(F.gelu(self.ff1(self.ln_ff(f))), p, self.training)), p, self.training)


class Style(nn.Module):
    """Masked style matrix m_s = z_id ⊗ z_emo (flattened identity-major), mapped to the branch widths."""

    def __init__(self, cfg: MotusConfig):
        super().__init__()
        self.emotion = nn.Embedding(len(cfg.emotions), cfg.emotion_dim)
        self.identity = nn.Embedding(len(cfg.identities), cfg.identity_dim)
        self.to_motion = nn.Linear(cfg.style_dim, cfg.d_model)
        self.to_audio = nn.Linear(cfg.style_dim, cfg.audio_width)

    def matrix(self, emotion: torch.Tensor, identity: torch.Tensor, keep: torch.Tensor) -> torch.Tensor:
        m = self.identity(identity)[:, :, None] * self.emotion(emotion)[:, None, :]
        return m.flatten(1) * keep.to(m.dtype)[:, None]  # keep = 0: the unconditional (∅) style


class TimeEmbed(nn.Module):
    def __init__(self, cfg: MotusConfig):
        super().__init__()
        self.dim = cfg.d_model
        self.mlp = nn.Sequential(nn.Linear(cfg.d_model, cfg.d_model), nn.SiLU(), nn.Linear(cfg.d_model, cfg.d_model))
        self.to_audio = nn.Linear(cfg.d_model, cfg.audio_width)

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        return self.mlp(timestep_sinusoid(t, self.dim))


class MotionIn(nn.Module):
    """Read-in of the noisy motion plus the inpainting context, LMM-style empty tokens per part.

    h = W_x (x_t ⊙ V) + b + W_c (c ⊙ K) + W_m K + (1 - V) E, with V/K per (frame, part) expanded to
    columns; V = 0 hides a part of x_t (missing in the data, or masked in pretraining) and puts the
    learned empty token E[p] in its place; K = 1 marks clean known context c (continuation, keyframes).
    """

    def __init__(self, cfg: MotusConfig):
        super().__init__()
        self.x = nn.Linear(cfg.rep_dim, cfg.d_model)
        self.known = nn.Linear(cfg.rep_dim, cfg.d_model, bias=False)
        self.mask = nn.Linear(cfg.n_parts, cfg.d_model, bias=False)
        self.empty = nn.Parameter(torch.randn(cfg.n_parts, cfg.d_model) * 0.02)


class MMoFusion(nn.Module):
    def __init__(self, cfg: MotusConfig):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        d, a = cfg.d_model, cfg.audio_width
        self.register_buffer("col_part", torch.tensor(cfg.column_part, dtype=torch.long), persistent=False)
        from .diffusion import cosine_alphas_cumprod
        self.register_buffer("alphas_cumprod", torch.tensor(cosine_alphas_cumprod(cfg.diffusion_steps, cfg.cosine_s),
                                                            dtype=torch.float64), persistent=False)
        self.style = Style(cfg)
        self.time = TimeEmbed(cfg)
        self.motion_in = MotionIn(cfg)
        self.audio_in = nn.Linear(cfg.audio_dim, a)
        self.audio_empty = nn.Parameter(torch.randn(a) * 0.02)  # stands in for speech when it is dropped
        self.motion_enc = Encoder(cfg.motion_layers, d, cfg.heads, cfg.ffn, cfg.dropout, cfg.ln_eps)
        self.audio_enc = Encoder(cfg.audio_layers, a, cfg.audio_heads, cfg.audio_ffn, cfg.dropout, cfg.ln_eps)
        self.audio_to_motion = nn.Linear(a, d)
        self.fuse = Fuse(d, cfg.heads, cfg.ffn, cfg.dropout, cfg.ln_eps)
        self.concat = nn.Linear(3 * d, d)
        self.out_enc = Encoder(cfg.out_layers, d, cfg.heads, cfg.ffn, cfg.dropout, cfg.ln_eps)
        self.out = nn.Linear(d, cfg.rep_dim)
        if cfg.detail_taps:
            self.detail_conv = nn.Conv1d(cfg.rep_dim, cfg.rep_dim, cfg.detail_taps, padding=cfg.detail_taps // 2,
                                         groups=cfg.rep_dim, padding_mode="replicate")
            self.detail_gain = nn.Linear(d, cfg.rep_dim)
            init_detail(self)

    def parts_to_cols(self, m: torch.Tensor) -> torch.Tensor:
        return m[..., self.col_part]

    def forward(self, x_t, t, audio, emotion, identity, style_keep=None, known=None, known_mask=None,
                visible=None, audio_present=None, raw=False):
        """x_t (B,T,D) normalised; t (B,) step index; audio (B,T,A) normalised features;
        emotion/identity (B,) ids; style_keep (B,) 1 = conditional, 0 = ∅ style;
        known (B,T,D) normalised clean context; known_mask (B,T,P) or (B,T); visible (B,T,P);
        audio_present (B,) 0 = speech dropped. Returns x0 (B,T,D) normalised; raw=True returns the
        network's own output (v for prediction "v"), which is what the C++ graph computes."""
        b, n, _ = x_t.shape
        cfg = self.cfg
        ones = x_t.new_ones(b)
        style_keep = ones if style_keep is None else style_keep
        m_s = self.style.matrix(emotion, identity, style_keep)
        te = self.time(t)

        mi = self.motion_in
        if visible is None:
            h = mi.x(x_t)
        else:
            h = mi.x(x_t * self.parts_to_cols(visible)) + (1.0 - visible) @ mi.empty
        if known_mask is not None:
            if known_mask.dim() == 2:
                known_mask = known_mask[..., None].expand(b, n, cfg.n_parts)
            h = h + mi.known(known * self.parts_to_cols(known_mask)) + mi.mask(known_mask)

        xm = torch.cat([self.style.to_motion(m_s)[:, None], h, te[:, None]], 1)
        xm = self.motion_enc(rotary(xm, cfg.rope_base, cfg.motion_rope_period))

        ha = self.audio_in(audio)
        if audio_present is not None:
            ap = audio_present.to(ha.dtype)[:, None, None]
            ha = ha * ap + self.audio_empty * (1.0 - ap)
        xa = torch.cat([self.style.to_audio(m_s)[:, None], ha, self.time.to_audio(te)[:, None]], 1)
        xa = self.audio_to_motion(self.audio_enc(rotary(xa, cfg.rope_base)))

        f = self.fuse(xm, xa)
        tok = torch.stack([xa[:, 0] + xa[:, -1], xm[:, 0] + xm[:, -1], f[:, 0] + f[:, -1]], 1)
        hyb = self.concat(torch.cat([xm[:, 1:-1], xa[:, 1:-1], f[:, 1:-1]], -1))
        y = self.out(self.out_enc(torch.cat([tok, hyb], 1))[:, 3:])
        if cfg.detail_taps:
            s = self.detail_conv(x_t.transpose(1, 2)).transpose(1, 2)
            y = y + self.detail_gain(te)[:, None, :] * (s - y)
        if raw or cfg.prediction == "x0":
            return y
        ab = self.alphas_cumprod[t.long()][:, None, None]
        return ab.sqrt().to(y.dtype) * x_t - (1 - ab).sqrt().to(y.dtype) * y


def init_detail(model: "MMoFusion") -> None:
    """The detail path as a no-op: an identity filter with zero gain, so turning it on in a trained
    model (train --detail-taps with --init) starts from that model's exact output."""
    with torch.no_grad():
        model.detail_conv.weight.zero_()
        model.detail_conv.weight[:, 0, model.cfg.detail_taps // 2] = 1.0
        model.detail_conv.bias.zero_()
        model.detail_gain.weight.zero_()
        model.detail_gain.bias.zero_()


def count_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def flops_per_forward(cfg: MotusConfig, frames: int) -> float:
    """Multiply-adds x 2 of one forward pass for a single window (matmuls and attention only)."""
    n = frames + 2
    d, a, D = cfg.d_model, cfg.audio_width, cfg.rep_dim

    def layer(width, ffn, length, kv=None):
        kv = length if kv is None else kv
        return 2 * (length * width * width * 2 + kv * width * width * 2 + length * width * ffn * 2
                    + 2 * length * kv * width)

    f = 2 * frames * d * D                           # x read-in (the known read-in is skipped when absent)
    f += cfg.motion_layers * layer(d, cfg.ffn, n)
    f += 2 * frames * a * cfg.audio_dim + cfg.audio_layers * layer(a, cfg.audio_ffn, n) + 2 * n * a * d
    f += layer(d, cfg.ffn, n)                        # fuse: cross-attention + FFN
    f += 2 * frames * 3 * d * d                      # concat -> d
    f += cfg.out_layers * layer(d, cfg.ffn, frames + 3)
    f += 2 * frames * d * D                          # output
    return float(f)
