"""MMoFusion's loss, masked by part availability (LMM): Huber(x0) + 0.1 velocity + 0.01 acceleration."""
from __future__ import annotations

import torch
import torch.nn.functional as F


def _speed(v: torch.Tensor) -> torch.Tensor:
    """(..., 3) displacements -> (...) their lengths, with no NaN gradient at rest."""
    return (v.square().sum(-1) + 1e-8).sqrt()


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
    has the same strokes, so the ceiling comes from the capture (`capture`), not the target.

    `identity_cap` (n_identities, J), dm per frame: a ceiling per speaker instead, each joint's
    speed quantile over all of that speaker's training capture (`identity_speed_ceilings`). The
    window's own fastest still counts where it is higher (2x/3x-downsampled windows move faster
    per frame). Why: the per-window ceiling also holds a stroke placed where the capture happened
    to rest to the capture's rest, which calmed all motion; a speaker-wide one only clips strokes
    faster than that speaker ever moves.

    `w_speed_hist`: the distance between the distributions of joint speeds of the prediction and
    of the capture over the batch, per joint: 1-D Wasserstein-1 (sorted speeds matched, L1), summed
    over joints and divided by the capture's summed mean joint speed. Only windows at
    t <= `speed_hist_t_max`, where the x0 prediction is close to what the sampler publishes (at high
    noise the best x0 is a blur and should move slower than the capture); `speed_hist_sigma` > 0
    measures the prediction after a Gaussian low-pass, as the runtime publishes it, and
    `speed_hist_joints` restricts it to some joints, and `speed_hist_group` "identity" matches each
    speaker's windows to that speaker's capture instead of pooling the batch; `speed_hist_identities`
    applies it to those speakers' windows only (training/HISTORY.md, "After sd8"). Why: a step-distilled student kept the mean
    speed but narrowed its spread (joint-speed Hellinger 0.201 against its teacher's 0.158,
    MODEL_CARD.md); the position and velocity losses pull each frame toward the target, not the
    shape of the speed distribution, and a speed-ratio term would only match the mean."""

    def __init__(self, mean, std, w_pos: float, w_pvel: float, w_speed_cap: float = 0.0,
                 speed_cap_margin: float = 1.0, identity_cap: torch.Tensor | None = None,
                 w_speed_hist: float = 0.0, speed_hist_t_max: int = 150, speed_hist_sigma: float = 0.0,
                 speed_hist_joints: list[int] | None = None, speed_hist_group: str = "batch",
                 speed_hist_identities: list[int] | None = None):
        from . import representation as R, skeleton as sk
        self.mean = torch.as_tensor(mean, dtype=torch.float32)
        self.std = torch.as_tensor(std, dtype=torch.float32)
        self.w_pos, self.w_pvel, self.w_speed_cap = w_pos, w_pvel, w_speed_cap
        self.speed_cap_margin = speed_cap_margin   # the ceiling is this many times the capture's fastest
        self.first_col = torch.as_tensor(R.ROT6D_COLUMN, dtype=torch.long)
        self.parents = [int(p) for p in sk.canonical().parents]
        self.identity_cap = None if identity_cap is None else torch.as_tensor(identity_cap, dtype=torch.float32)
        self.w_speed_hist, self.speed_hist_t_max = w_speed_hist, speed_hist_t_max
        self.speed_hist_sigma = speed_hist_sigma   # frames; > 0: the prediction low-passed first, as published
        self.speed_hist_joints = speed_hist_joints   # None: every joint; else these (e.g. the evaluator's)
        self.speed_hist_group = speed_hist_group     # "batch": one pooled distribution; "identity": one per speaker
        self.speed_hist_identities = speed_hist_identities   # None: every speaker's windows; else only these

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
                 capture: torch.Tensor | None = None, identity: torch.Tensor | None = None,
                 t: torch.Tensor | None = None):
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
            with torch.no_grad():
                cap = (_speed(pc[:, 1:] - pc[:, :-1]) * wv).amax(dim=1, keepdim=True)  # (B,1,J)
                if self.identity_cap is not None and identity is not None:
                    cap = torch.maximum(cap, self.identity_cap.to(cap.device)[identity.long()][:, None])
                cap = self.speed_cap_margin * cap
            over = torch.relu(_speed(vp) - cap)
            excess = _masked_mean(over, wv)
            total = total + self.w_speed_cap * excess
            parts["speed_excess"] = float(excess.detach())
        if self.w_speed_hist > 0 and t is not None:
            sel = t.to(pred.device) <= self.speed_hist_t_max
            if self.speed_hist_identities is not None and identity is not None:
                sel = sel & torch.isin(identity.to(pred.device).long(),
                                       torch.as_tensor(self.speed_hist_identities, device=pred.device))
            if bool(sel.any()):
                pc = pt if capture is None else self.positions(capture)
                ps = gaussian_smooth_time(pp, self.speed_hist_sigma) if self.speed_hist_sigma > 0 else pp
                j = slice(None) if self.speed_hist_joints is None else self.speed_hist_joints
                v, vr = (ps[:, 1:] - ps[:, :-1])[sel][:, :, j], (pc[:, 1:] - pc[:, :-1])[sel][:, :, j]
                wv = (wj[:, 1:] * wj[:, :-1])[sel][:, :, j]
                if self.speed_hist_group == "identity" and identity is not None:
                    hist = grouped_speed_distribution_distance(v, vr, wv, identity.to(pred.device)[sel])
                else:
                    hist = speed_distribution_distance(v, vr, wv)
                total = total + self.w_speed_hist * hist
                parts["speed_hist"] = float(hist.detach())
        return total, parts


def gaussian_smooth_time(x: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B,T,...) -> the same, low-passed along T by a Gaussian of `sigma` frames (edges repeated).
    sigma 1 at 30 fps has its -3 dB point near 4 Hz, the runtime's output low-pass (pose_smoother.h)."""
    r = max(1, int(round(3 * sigma)))
    k = torch.exp(-0.5 * (torch.arange(-r, r + 1, dtype=x.dtype, device=x.device) / sigma) ** 2)
    k = k / k.sum()
    shape = x.shape
    y = x.reshape(shape[0], shape[1], -1).transpose(1, 2).reshape(-1, 1, shape[1])   # (B*C, 1, T)
    y = torch.nn.functional.pad(y, (r, r), mode="replicate")
    y = torch.nn.functional.conv1d(y, k.view(1, 1, -1))
    return y.reshape(shape[0], -1, shape[1]).transpose(1, 2).reshape(shape)


def speed_distribution_distance(vel: torch.Tensor, vel_ref: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """(B,T,J,3) frame-to-frame displacements of a prediction and a reference, (B,T,J) 1 where a
    joint counts -> Σ_j W1(speeds of joint j) / Σ_j mean reference speed of j (0 = the same
    distributions; every speed doubled gives 1). Invalid entries are 0 in both, so they sort to the
    same places and cancel; joints with under 8 valid frames are left out."""
    m = (valid > 0.5).to(vel.dtype).flatten(0, 1)                     # (N, J)
    a = (_speed(vel).flatten(0, 1) * m).sort(dim=0).values
    b = (_speed(vel_ref).flatten(0, 1) * m).sort(dim=0).values.detach()
    n = m.sum(0)
    use = n >= 8
    if not bool(use.any()):
        return vel.sum() * 0.0
    w1 = (a - b).abs().sum(0) / n.clamp(min=1)
    ref = b.sum(0) / n.clamp(min=1)
    # One scale for all joints (their summed mean speeds), not one each: a joint the capture
    # barely moves would otherwise turn millimetres of motion into a large relative error.
    return w1[use].sum() / (ref[use].sum() + 1e-3)


def grouped_speed_distribution_distance(vel: torch.Tensor, vel_ref: torch.Tensor, valid: torch.Tensor,
                                        group: torch.Tensor) -> torch.Tensor:
    """speed_distribution_distance within each group of windows (`group` (B,), e.g. the speaker),
    averaged with each group's share of the windows. Why: pooled over a batch of two speakers, the
    sorted matching can pair one speaker's predicted speeds with the other's captured ones. (It was
    not what made sh3's ZEGGS BeatAlign overshoot: sh5 in training/HISTORY.md, "After sd8".)"""
    total = vel.sum() * 0.0
    for g in group.unique():
        k = group == g
        total = total + k.to(vel.dtype).mean() * speed_distribution_distance(vel[k], vel_ref[k], valid[k])
    return total


def identity_speed_ceilings(clips, n_identities: int, quantile: float = 0.999) -> torch.Tensor:
    """(n_identities, J) each joint's speed `quantile` over every frame of each identity's clips
    (un-normalised reps; dm per frame, Hips-relative, as PositionLoss measures). An identity with
    no clips gets +inf: no ceiling beyond its windows' own."""
    from .representation import torch_local_positions
    per: dict[int, list[torch.Tensor]] = {}
    with torch.no_grad():
        for c in clips:
            if c.frames < 2:
                continue
            p = torch_local_positions(torch.as_tensor(c.rep, dtype=torch.float32))
            p = (p - p[..., :1, :]) * 10.0
            per.setdefault(int(c.identity), []).append((p[1:] - p[:-1]).norm(dim=-1))   # (T-1, J)
    j = next(iter(per.values()))[0].shape[-1] if per else 1
    out = torch.full((n_identities, j), float("inf"))
    for i, vs in per.items():
        if 0 <= i < n_identities:
            v = torch.cat(vs)
            if v.shape[0] > 200_000:   # torch.quantile's input limit; a strided subsample keeps the tail's shape
                v = v[:: (v.shape[0] + 199_999) // 200_000]
            out[i] = torch.quantile(v, quantile, dim=0)
    return out
