"""Widen a trained model's motion branch k times without changing what it computes.

python -m motus_train.widen --model IN.safetensors --out OUT.safetensors --factor 3 [--jitter 0.01]

Why: the shipped width (128) is below the motion representation's (316 columns; "The width is the
limit" in training/HISTORY.md), and a model of the paper's width trained from scratch
needs far more compute than two CPU cores have. Growing the trained model keeps everything it has
learnt and lets further training (train --init OUT.safetensors) use the extra width.

How: every d-wide activation of the motion branch, the fusion stage and the output stage becomes
k copies of itself, [u, u, ..., u], and every layer is rewritten to map copies to copies:
  - a layer that writes d-space repeats its output rows (and bias) k times;
  - a layer that reads d-space repeats its input columns k times and divides them by k;
  - LayerNorm over k copies has the mean and variance of one copy, so its weights just repeat;
  - attention keeps its head size and gets k times the heads, each an exact copy of one old head;
  - FFN hidden units repeat k times as well, so every FFN is k times wider;
  - the motion rotary keeps the old width as its period (config motion_rope_period), so each copy
    is rotated as the original was;
  - the time embedding's sinusoid at width kd holds the old one's frequencies at every k-th pair:
    the first time-MLP layer reads only those.
The audio branch keeps its width. The widened network gives the same output up to float rounding
(checked on every call); `--jitter` then adds small noise so the copies can learn different things
(dropout alone also separates them in training).
"""
from __future__ import annotations

import argparse
import json
import sys

import torch

from .config import MotusConfig
from .model import MMoFusion, count_params


def _rows(w: torch.Tensor, k: int) -> torch.Tensor:
    """Output (first) dim repeated: a layer writing d-space writes k copies."""
    return w.repeat(k, *([1] * (w.dim() - 1)))


def _cols(w: torch.Tensor, k: int) -> torch.Tensor:
    """Input (last) dim repeated and divided by k: a layer reading k copies reads their mean."""
    return w.repeat(*([1] * (w.dim() - 1)), k) / k


def widened_config(cfg: MotusConfig, k: int) -> MotusConfig:
    d = MotusConfig.from_dict(cfg.to_dict())
    d.d_model, d.ffn, d.heads = cfg.d_model * k, cfg.ffn * k, cfg.heads * k
    d.motion_rope_period = cfg.motion_rope_period or cfg.d_model
    return d.validate()


def widen(model: MMoFusion, k: int, jitter: float = 0.0, seed: int = 0) -> MMoFusion:
    """A new MMoFusion k times wider in the motion branch that computes what `model` computes."""
    if k < 1:
        raise ValueError(f"widen factor must be >= 1, got {k}")
    cfg = model.cfg
    d = cfg.d_model
    src = {n: p.detach().clone() for n, p in model.state_dict().items()}
    out: dict[str, torch.Tensor] = {}
    for name, w in src.items():
        mod, _, leaf = name.rpartition(".")
        if name.startswith("audio_enc.") or name.startswith("style.emotion") or name.startswith("style.identity") \
                or name.startswith("detail_conv.") or name in ("audio_empty", "audio_in.weight", "audio_in.bias",
                                                             "style.to_audio.weight", "style.to_audio.bias",
                                                             "time.to_audio.bias", "out.bias", "detail_gain.bias"):
            out[name] = w                                            # no d-space on either side
        elif name == "time.mlp.0.weight":
            # Reads sinusoid(t, k d): old pair j's frequency sits at new pair k j.
            new = torch.zeros(d * k, d * k, dtype=w.dtype)
            idx = torch.arange(d // 2)
            new[:, 2 * k * idx] = _rows(w[:, 2 * idx], k)
            new[:, 2 * k * idx + 1] = _rows(w[:, 2 * idx + 1], k)
            out[name] = new
        elif name == "concat.weight":                                 # reads [xm | xa | f], writes d
            parts = [_cols(w[:, i * d:(i + 1) * d], k) for i in range(3)]
            out[name] = _rows(torch.cat(parts, 1), k)
        elif name == "motion_in.empty":                               # (parts, d): added to d-space
            out[name] = w.repeat(1, k)
        elif name in ("time.to_audio.weight", "out.weight", "detail_gain.weight"):
            out[name] = _cols(w, k)                                   # reads d-space only
        elif leaf == "bias" or (mod.rpartition(".")[2].startswith("ln") and leaf == "weight"):
            out[name] = _rows(w, k)                                   # biases and LayerNorm gains of d / ffn
        elif name in ("style.to_motion.weight", "motion_in.x.weight", "motion_in.known.weight",
                      "motion_in.mask.weight", "audio_to_motion.weight"):
            out[name] = _rows(w, k)                                   # writes d-space only
        elif w.dim() == 2:                                            # d->d, d->ffn, ffn->d: both sides
            out[name] = _rows(_cols(w, k), k)
        else:
            raise ValueError(f"widen: no rule for {name} {tuple(w.shape)}")
    wide = MMoFusion(widened_config(cfg, k))
    wide.load_state_dict(out, strict=True)
    add_jitter(wide, jitter, seed)
    return wide.eval()


def add_jitter(model: MMoFusion, jitter: float, seed: int = 0) -> None:
    """In place: noise of `jitter` x each matrix's std, so widened copies can drift apart."""
    if jitter <= 0:
        return
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            if p.dim() >= 2 and p.std() > 0:
                p.add_(torch.randn(p.shape, generator=g) * (jitter * float(p.std())))


def check_same(narrow: MMoFusion, wide: MMoFusion, frames: int = 40, seed: int = 0) -> float:
    """Largest |difference| of the two networks' outputs on random inputs, with inpainting context."""
    cfg = narrow.cfg
    g = torch.Generator().manual_seed(seed)
    b = 2
    x = torch.randn(b, frames, cfg.rep_dim, generator=g)
    a = torch.randn(b, frames, cfg.audio_dim, generator=g)
    t = torch.randint(0, cfg.diffusion_steps, (b,), generator=g)
    emo = torch.randint(0, len(cfg.emotions), (b,), generator=g)
    ide = torch.randint(0, len(cfg.identities), (b,), generator=g)
    keep = torch.tensor([1.0, 0.0])
    kn = torch.randn(b, frames, cfg.rep_dim, generator=g)
    km = (torch.rand(b, frames, generator=g) > 0.5).float()
    with torch.no_grad():
        y0 = narrow.eval()(x, t, a, emo, ide, keep, kn, km, raw=True)
        y1 = wide.eval()(x, t, a, emo, ide, keep, kn, km, raw=True)
    return float((y0 - y1).abs().max())


def main(argv=None) -> int:
    from .export import load, save
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="exported model (.safetensors) to widen")
    ap.add_argument("--out", required=True)
    ap.add_argument("--factor", type=int, default=3, help="k: d_model, ffn and heads times k (3: 128 -> 384)")
    ap.add_argument("--jitter", type=float, default=0.0,
                    help="noise added to each widened matrix, as a fraction of its std (0: exact)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--half", action="store_true", help="store the weights as float16 (export --half)")
    args = ap.parse_args(argv)
    try:
        narrow, stats, info = load(args.model)
    except (OSError, ValueError, RuntimeError) as e:
        print(f"error: {args.model}: cannot read model ({e})", file=sys.stderr)
        return 1
    if args.factor < 1 or args.factor > 8:
        print(f"error: --factor {args.factor}: expected 1 to 8", file=sys.stderr)
        return 2
    wide = widen(narrow, args.factor)
    err = check_same(narrow, wide)
    if err > 1e-4:   # a rule above is wrong: never write a model that silently differs
        print(f"error: {args.model}: widened network differs from the original by {err:.2e}", file=sys.stderr)
        return 1
    add_jitter(wide, args.jitter, args.seed)
    info = dict(info)
    info["widened"] = {"from_d_model": narrow.cfg.d_model, "factor": args.factor, "jitter": args.jitter,
                       "max_abs_diff": err, "history": info.get("history", info.get("version", ""))}
    save(args.out, wide, stats, info, half=args.half)
    c = wide.cfg
    print(f"wrote {args.out}: {count_params(wide)} parameters (was {count_params(narrow)}), d_model {c.d_model}, "
          f"ffn {c.ffn}, heads {c.heads}; max |difference| before jitter {err:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
