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


class PositionLoss:
    """Forward-kinematics loss on joint positions (relative to the Hips, in decimetres): L1 on
    positions and on their frame-to-frame differences.

    Why: with rotation losses alone the model mixed two ways of posing an arm (upper-arm twist vs
    forearm deviation, which the sources disagree on) frame by frame; each frame's 6D columns were
    close to one capture or the other, but the wrist jumped by decimetres between frames. Positions
    see those jumps; the rotation columns do not. A joint counts only where its whole chain to the
    Hips is captured (per-column loss weights).

    `w_speed_cap`: a hinge on every joint's speed beyond the fastest that joint moves in the
    window's capture. Why: the guided model's hands make a few strokes twice as fast as the
    speaker ever moves (held-out BEAT2: raw peak 4.6 m/s against the capture's 2.18), and these
    few frames set the hand-acceleration p99. A distillation target is the teacher's output, which
    has the same strokes, so the ceiling comes from the capture (`capture`), not the target."""

    def __init__(self, mean, std, w_pos: float, w_pvel: float, w_speed_cap: float = 0.0,
                 speed_cap_margin: float = 1.0):
        from . import representation as R, skeleton as sk
        self.mean = torch.as_tensor(mean, dtype=torch.float32)
        self.std = torch.as_tensor(std, dtype=torch.float32)
        self.w_pos, self.w_pvel, self.w_speed_cap = w_pos, w_pvel, w_speed_cap
        self.speed_cap_margin = speed_cap_margin   # the ceiling is this many times the capture's fastest
        self.first_col = torch.as_tensor(R.ROT6D_COLUMN, dtype=torch.long)
        self.parents = [int(p) for p in sk.canonical().parents]

    def chain_weight(self, weight: torch.Tensor) -> torch.Tensor:
        """(B,T,D) column weights -> (B,T,J): 1 where the joint and all its ancestors are captured."""
        own = weight[..., self.first_col.to(weight.device)]
        out = [None] * len(self.parents)
        for j, p in enumerate(self.parents):
            out[j] = own[..., j] if p < 0 else own[..., j] * out[p]
        return torch.stack(out, -1)

    def positions(self, x: torch.Tensor) -> torch.Tensor:
        """(B,T,D) normalised representation -> (B,T,J,3) joint positions relative to the Hips, dm."""
        from .representation import torch_local_positions
        p = torch_local_positions(x * self.std.to(x.device) + self.mean.to(x.device))
        return (p - p[..., :1, :]) * 10.0

    def __call__(self, pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor,
                 capture: torch.Tensor | None = None):
        pp, pt = self.positions(pred), self.positions(target)
        wj = self.chain_weight(weight)
        w = wj[..., None].expand_as(pp)
        pos = _masked_mean((pp - pt).abs(), w)
        vp = pp[:, 1:] - pp[:, :-1]
        dv = vp - (pt[:, 1:] - pt[:, :-1])
        pvel = _masked_mean(dv.abs(), w[:, 1:] * w[:, :-1])
        total = self.w_pos * pos + self.w_pvel * pvel
        parts = {"pos": float(pos.detach()), "pvel": float(pvel.detach())}
        if self.w_speed_cap > 0:
            pc = pt if capture is None else self.positions(capture)
            wv = wj[:, 1:] * wj[:, :-1]                                   # (B,T-1,J)
            speed = lambda v: (v.square().sum(-1) + 1e-8).sqrt()          # no NaN gradient at rest
            with torch.no_grad():
                cap = self.speed_cap_margin * (speed(pc[:, 1:] - pc[:, :-1]) * wv).amax(dim=1, keepdim=True)  # (B,1,J)
            over = torch.relu(speed(vp) - cap)
            excess = _masked_mean(over, wv)
            total = total + self.w_speed_cap * excess
            parts["speed_excess"] = float(excess.detach())
        return total, parts
