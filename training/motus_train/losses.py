"""MMoFusion's loss, masked by part availability (LMM): Huber(x0) + 0.1 velocity + 0.01 acceleration."""
from __future__ import annotations

import torch
import torch.nn.functional as F


def _masked_mean(v: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    return (v * w).sum() / w.sum().clamp_min(1.0)


def diffusion_loss(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor,
                   w_vel: float = 0.1, w_acc: float = 0.01) -> tuple[torch.Tensor, dict]:
    """pred/target (B,T,D); weight (B,T,D) = 1 where the capture has that column's part.
    Velocity/acceleration terms count a difference only where all frames it spans are weighted."""
    huber = _masked_mean(F.smooth_l1_loss(pred, target, reduction="none"), weight)
    dv_p, dv_t = pred[:, 1:] - pred[:, :-1], target[:, 1:] - target[:, :-1]
    wv = weight[:, 1:] * weight[:, :-1]
    vel = _masked_mean((dv_p - dv_t) ** 2, wv)
    da_p, da_t = dv_p[:, 1:] - dv_p[:, :-1], dv_t[:, 1:] - dv_t[:, :-1]
    acc = _masked_mean((da_p - da_t) ** 2, wv[:, 1:] * wv[:, :-1])
    total = huber + w_vel * vel + w_acc * acc
    return total, {"huber": float(huber.detach()), "vel": float(vel.detach()), "acc": float(acc.detach())}
