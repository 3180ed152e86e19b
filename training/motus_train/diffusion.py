"""Cosine-schedule x0-prediction diffusion: q_sample, DDPM and DDIM (respaced), guidance, inpainting.

The sampler is separate from the denoiser: `denoise(x_t, t) -> x0` is any callable. The C++ sampler
(runtime/model/) implements the same step() formulas; EXPORT.md writes them out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import torch

from .limits import FALLBACK_OFFLINE_STEPS


def cosine_alphas_cumprod(steps: int, s: float = 0.008) -> np.ndarray:
    """Nichol & Dhariwal: beta_i = min(1 - abar(i+1)/abar(i), 0.999), abar(u) = cos²((u/N + s)/(1 + s) π/2)."""
    f = lambda u: math.cos((u / steps + s) / (1 + s) * math.pi / 2) ** 2
    betas = np.array([min(1 - f(i + 1) / f(i), 0.999) for i in range(steps)], dtype=np.float64)
    return np.cumprod(1.0 - betas)


def respaced_timesteps(steps: int, n: int) -> list[int]:
    """n original step indices, evenly spread over [0, steps-1] and rounded, ascending."""
    if not 1 <= n <= steps:
        raise ValueError(f"sampler steps must be in 1..{steps}, got {n}")
    if n == 1:
        return [steps - 1]
    return sorted({int(round(i * (steps - 1) / (n - 1))) for i in range(n)})


@dataclass
class Schedule:
    alphas_cumprod: np.ndarray  # float64 (N,)

    @classmethod
    def cosine(cls, steps: int = 1000, s: float = 0.008) -> "Schedule":
        return cls(cosine_alphas_cumprod(steps, s))

    @property
    def steps(self) -> int:
        return len(self.alphas_cumprod)

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        ab = torch.as_tensor(self.alphas_cumprod, dtype=x0.dtype, device=x0.device)[t]
        shape = (-1,) + (1,) * (x0.dim() - 1)
        return ab.sqrt().view(shape) * x0 + (1 - ab).sqrt().view(shape) * noise


Denoiser = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def guided(model, audio, emotion, identity, guidance: float, known=None, known_mask=None,
           uncond: str = "style", speech: bool = True, visible=None, style_keep=None,
           audio_present=None) -> Denoiser:
    """x0 = uncond + ω (cond − uncond): cond and ∅ passes batched as one 2B forward.
    uncond "style" (MMoFusion): the ∅ pass drops the style only, never the speech.
    uncond "speech": it drops the speech as well (the model's audio_empty token, trained by LMM's
    speech-dropped batches), so ω scales the speech-driven motion itself; EXPORT.md has the figures.
    style_keep / audio_present (B,) are the cond pass's own flags (default: all kept), as a
    training batch carries them (train.Distill); visible (B,T,P) goes to both passes."""
    if uncond not in ("style", "speech"):
        raise ValueError(f"uncond must be 'style' or 'speech', got {uncond!r}")
    b = audio.shape[0]

    def run(x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        present = audio_present
        if not speech:
            present = torch.zeros(b).to(x_t)
        if guidance == 1.0:
            return model(x_t, t, audio, emotion, identity, style_keep, known, known_mask, visible=visible,
                         audio_present=present)
        keep = torch.cat([torch.ones(b).to(x_t) if style_keep is None else style_keep, torch.zeros(b).to(x_t)])
        if uncond == "speech":
            present = torch.cat([torch.ones(b).to(x_t) if present is None else present, torch.zeros(b).to(x_t)])
        elif present is not None:
            present = torch.cat([present, present])
        dup = lambda v: None if v is None else torch.cat([v, v])
        out = model(dup(x_t), dup(t), dup(audio), dup(emotion), dup(identity), keep, dup(known), dup(known_mask),
                    visible=dup(visible), audio_present=present)
        cond, uncond_out = out[:b], out[b:]
        return uncond_out + guidance * (cond - uncond_out)

    return run


def _clamp(x, known, known_cols, schedule, t_index, generator, noise=None):
    """Inpainting: known entries of x_t are replaced by the known motion noised to the same level."""
    if known is None:
        return x
    if t_index < 0:
        noised = known
    else:
        if noise is None:
            noise = torch.randn(known.shape, generator=generator, dtype=known.dtype)
        noised = schedule.q_sample(known, torch.full((known.shape[0],), t_index, dtype=torch.long), noise)
    return known_cols * noised + (1 - known_cols) * x


@torch.no_grad()
def sample(denoise: Denoiser, shape, schedule: Schedule, kind: str = "ddim", steps: int = FALLBACK_OFFLINE_STEPS,
           eta: float = 0.0, generator: Optional[torch.Generator] = None,
           known: Optional[torch.Tensor] = None, known_cols: Optional[torch.Tensor] = None,
           x_T: Optional[torch.Tensor] = None,
           clamp_noise: Optional[Callable[[int], torch.Tensor]] = None) -> torch.Tensor:
    """Runs the reverse process over respaced steps τ_n > ... > τ_1 and returns x0.

    ddim: x_prev = sqrt(ab_prev) x0 + sqrt(1 - ab_prev - σ²) eps + σ z, eps = (x_t - sqrt(ab) x0)/sqrt(1-ab),
          σ = eta sqrt((1-ab_prev)/(1-ab) (1 - ab/ab_prev)).
    ddpm: the posterior q(x_prev | x_t, x0) of the respaced chain, fixed-small variance
          β' = 1 - ab/ab_prev, var = β' (1-ab_prev)/(1-ab).
    ab_prev is 1 after the last step. known_cols (same shape as x, 1 = known) clamps inpainted entries;
    clamp_noise(i), when given, is the noise that clamps them at step i (the C++ engine draws it
    from its own seeded streams, so a parity test passes the same numbers in)."""
    ts = respaced_timesteps(schedule.steps, steps if steps > 0 else schedule.steps)[::-1]
    ac = schedule.alphas_cumprod
    x = torch.randn(shape, generator=generator) if x_T is None else x_T.clone()
    b = shape[0]
    for i, t in enumerate(ts):
        t_prev = ts[i + 1] if i + 1 < len(ts) else -1
        ab, ab_prev = float(ac[t]), (float(ac[t_prev]) if t_prev >= 0 else 1.0)
        x = _clamp(x, known, known_cols, schedule, t, generator, None if clamp_noise is None else clamp_noise(i))
        x0 = denoise(x, torch.full((b,), t, dtype=torch.long))
        if t_prev < 0:
            x = x0
            break
        if kind == "ddim":
            eps = (x - math.sqrt(ab) * x0) / math.sqrt(1 - ab)
            sigma = eta * math.sqrt((1 - ab_prev) / (1 - ab) * (1 - ab / ab_prev))
            x = math.sqrt(ab_prev) * x0 + math.sqrt(max(1 - ab_prev - sigma ** 2, 0.0)) * eps
            if sigma > 0:
                x = x + sigma * torch.randn(shape, generator=generator)
        elif kind == "ddpm":
            beta = 1 - ab / ab_prev
            c0 = math.sqrt(ab_prev) * beta / (1 - ab)
            ct = math.sqrt(1 - beta) * (1 - ab_prev) / (1 - ab)
            var = beta * (1 - ab_prev) / (1 - ab)
            x = c0 * x0 + ct * x + math.sqrt(var) * torch.randn(shape, generator=generator)
        else:
            raise ValueError(f"unknown sampler {kind!r} (ddim|ddpm)")
    return _clamp(x, known, known_cols, schedule, -1, generator)
