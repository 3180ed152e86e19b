"""Train MMoFusion: LMM masked pretraining on motion-only capture, then fine-tuning on paired speech.

  python -m motus_train.train --phase pretrain --data data --out training/checkpoints/pre.pt --minutes 20
  python -m motus_train.train --phase finetune --data data --init training/checkpoints/pre.pt \\
      --out training/checkpoints/ft.pt --minutes 20
  python -m motus_train.train --resume training/checkpoints/ft.pt --minutes 10   # continue a run

Checkpoints hold model, EMA, optimiser, config, step, phase and normalisation statistics; --resume
takes the architecture and phase from the checkpoint. Only rank 0 logs and saves (torchrun DDP).
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from . import corpus
from .config import MotusConfig, default_config, paper_config, tiny_config
from .diffusion import Schedule, guided, respaced_timesteps
from . import skeleton as sk
from .fgd import EVAL_BONES
from .losses import PositionLoss, diffusion_loss, identity_speed_ceilings
from .model import MMoFusion, count_params
from .windows import MaskSettings, WindowSampler, compute_stats


def lr_at(step: int, base: float, warmup: int, total: int, floor: float = 0.1) -> float:
    if step < warmup:
        return base * (step + 1) / warmup
    p = min(1.0, (step - warmup) / max(1, total - warmup))
    return base * (floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * p)))


def to_torch(batch: dict, device="cpu") -> dict:
    return {k: torch.from_numpy(v).to(device) for k, v in batch.items()}


@dataclass
class Distill:
    """Guidance distillation (Meng et al., CVPR 2023, stage one): the student learns, in one pass,
    the teacher's guided x0 = ∅ + ω (cond − ∅), so the runtime can sample at ω = 1 and skip the
    unconditional half of every step. The ∅ pass is built as the runtime builds it (style dropped;
    with uncond "speech" the speech as well). Where a window's own conditioning already drops
    both, cond equals ∅ and the target is the teacher's plain output, so the student's ∅ pass
    stays the teacher's and further guidance on top of it still means what it did."""
    teacher: torch.nn.Module
    guidance: float
    uncond: str

    def sample_t(self, n: int, gen: torch.Generator | None, steps: int) -> torch.Tensor:
        return torch.randint(0, steps, (n,), generator=gen)

    @torch.no_grad()
    def target(self, x_t, t, b: dict) -> torch.Tensor:
        return guided(self.teacher, b["audio"], b["emotion"], b["identity"], self.guidance, known=b["x0"],
                      known_mask=b["known_mask"], uncond=self.uncond, visible=b["visible"],
                      style_keep=b["keep"], audio_present=b["audio_present"])(x_t, t)


@dataclass
class StepDistill(Distill):
    """Progressive distillation of the sampler (Salimans & Ho, ICLR 2022). The student samples DDIM
    on an N-step grid, respaced as the runtime respaces (respaced_timesteps), and learns at each grid
    step τ the x0 whose one DDIM step to the next grid step τ' lands where two of the teacher's
    land (τ → the midpoint → τ', each pass the teacher's guided x0 as in Distill). N forwards then
    do what 2N did; each round halves again (8 → 4 → 2 → 1). `substeps` K > 2 has the teacher take
    K steps per student step (N forwards doing what KN did, in one round, at K teacher passes per
    training step). Known frames are clamped between the teacher's steps as the runtime clamps
    them at every step. Training states come from forward-noised capture at the grid's steps, as
    in the paper: no sampling chains are run."""
    steps: int = 4
    substeps: int = 2   # teacher steps per student step: 2 in the paper; more reaches a finer teacher in one round
    alphas_cumprod: np.ndarray | None = None
    col_part: np.ndarray | None = None

    def __post_init__(self):
        self.grid = torch.tensor(respaced_timesteps(len(self.alphas_cumprod), self.steps))
        self.ac = torch.as_tensor(self.alphas_cumprod, dtype=torch.float64)

    def sample_t(self, n: int, gen: torch.Generator | None, steps: int) -> torch.Tensor:
        return self.grid[torch.randint(0, len(self.grid), (n,), generator=gen)]

    def _ab(self, t: torch.Tensor) -> torch.Tensor:
        # ᾱ at t in float64 (the coefficients near t = 0 divide by 1 − ᾱ), 1 where t < 0 (after the last step)
        return torch.where(t >= 0, self.ac[t.clamp(min=0)], torch.ones((), dtype=torch.float64))

    @staticmethod
    def _bcast(c: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return c.to(like).view(-1, *([1] * (like.dim() - 1)))

    def ddim(self, x, x0, ab, ab_next):
        """DDIM (η = 0) from level ab to ab_next: x' = c_x x + c_0 x0."""
        c_x = ((1 - ab_next) / (1 - ab)).sqrt()
        return self._bcast(c_x, x) * x + self._bcast(ab_next.sqrt() - c_x * ab.sqrt(), x) * x0

    @torch.no_grad()
    def target(self, x_t, t, b: dict) -> torch.Tensor:
        tc = t.cpu()
        i = torch.searchsorted(self.grid, tc)
        nxt = torch.where(i > 0, self.grid[(i - 1).clamp(min=0)], torch.full_like(tc, -1))
        k = self.substeps
        cols = (None if self.col_part is None else    # known entries, as the runtime clamps them each step
                b["known_mask"][..., torch.as_tensor(self.col_part, device=x_t.device)])
        x, at = x_t, tc
        for j in range(1, k + 1):   # the teacher's k DDIM steps from τ to τ', evenly spread
            to = nxt if j == k else torch.div((k - j) * tc + j * nxt.clamp(min=0), k, rounding_mode="floor")
            ab, ab_to = self._ab(at), self._ab(to)
            x = self.ddim(x, super().target(x, at.to(t.device), b), ab, ab_to)
            if j < k and cols is not None:
                fresh = (self._bcast(ab_to.sqrt(), x_t) * b["x0"]
                         + self._bcast((1 - ab_to).sqrt(), x_t) * torch.randn_like(x_t))
                x = cols * fresh + (1 - cols) * x
            at = to
        # the x0 whose one DDIM step takes x_t to the teacher's x at τ': x = c_x x_t + c_0 x0
        ab, ab_next = self._ab(tc), self._ab(nxt)
        c_x = ((1 - ab_next) / (1 - ab)).sqrt()
        c_0 = ab_next.sqrt() - c_x * ab.sqrt()
        return (x - self._bcast(c_x, x_t) * x_t) / self._bcast(c_0, x_t)


def step_loss(model, schedule: Schedule, b: dict, gen: torch.Generator | None = None,
              w_vel: float = 0.1, w_acc: float = 0.01, pos_loss=None, distill: Distill | None = None):
    x0 = b["x0"]
    n = x0.shape[0]
    t = (torch.randint(0, schedule.steps, (n,), generator=gen) if distill is None
         else distill.sample_t(n, gen, schedule.steps)).to(x0.device)
    noise = torch.randn(x0.shape, generator=gen).to(x0.device)
    x_t = schedule.q_sample(x0, t, noise)
    pred = model(x_t, t, b["audio"], b["emotion"], b["identity"], b["keep"], known=x0,
                 known_mask=b["known_mask"], visible=b["visible"], audio_present=b["audio_present"])
    target = x0 if distill is None else distill.target(x_t, t, b)
    loss, parts = diffusion_loss(pred, target, b["weight"], w_vel, w_acc)
    if pos_loss is not None:
        extra, more = pos_loss(pred, target, b["weight"], capture=x0, identity=b["identity"], t=t)
        loss, parts = loss + extra, {**parts, **more}
    return loss, parts


@torch.no_grad()
def validate(model, schedule, batches, distill: Distill | None = None) -> dict:
    """Held-out loss against the capture, or, when distilling, against the teacher's guided x0."""
    model.eval()
    gen = torch.Generator().manual_seed(1234)
    tot = {"loss": 0.0, "huber": 0.0}
    for b in batches:
        loss, parts = step_loss(model, schedule, b, gen, distill=distill)
        tot["loss"] += float(loss) / len(batches)
        tot["huber"] += parts["huber"] / len(batches)
    model.train()
    return tot


def x0_to_v_init(m) -> None:
    """Turns x0-network weights into a v-network start: x0 = sqrt(ab) x_t - sqrt(1-ab) v with v equal
    to minus the old output gives x0 = sqrt(ab) x_t + sqrt(1-ab) x0_old, exact at low noise (where
    the x0 network could not copy its input) and the old model at high noise."""
    with torch.no_grad():
        m.out.weight.neg_()
        m.out.bias.neg_()


def load_init(path: str) -> dict:
    """A checkpoint to start from: a training checkpoint (.pt), or an exported model
    (.safetensors: the weights, config and statistics a new machine has from the repo; the
    optimiser starts fresh)."""
    if str(path).endswith(".safetensors"):
        from .export import load
        model, stats, info = load(path)
        sd = model.state_dict()
        return {"config": model.cfg.to_dict(), "stats": {k: np.asarray(v) for k, v in stats.items()},
                "model": sd, "ema": sd, "phase": info.get("phase", "finetune"), "info": info}
    return torch.load(path, map_location="cpu", weights_only=False)


def add_mirrored(clips: list) -> list:
    """Each paired take that has no mirrored twin in the corpus gains one (ZEGGS ships its own
    `_mirror_` takes; BEAT2 does not): twice the paired speech for the price of a reflection."""
    import dataclasses
    from . import representation as R
    names = {c.name for c in clips}
    extra = []
    for c in clips:
        twin = c.name.replace("_mirror_x_", "_x_") if "_mirror_" in c.name else c.name.replace("_x_", "_mirror_x_")
        if c.audio is None or twin in names and twin != c.name:
            continue
        extra.append(dataclasses.replace(c, name=c.name + "_mirrored", rep=R.mirror(c.rep).astype(np.float32),
                                         parts=R.mirror_parts(c.parts)))
    return clips + extra


def pick_device(name: str) -> torch.device:
    """auto: the GPU of this process's local rank when CUDA is there, else the CPU."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda":
        if not torch.cuda.is_available():
            raise SystemExit("error: --device cuda: no CUDA device is visible")
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return torch.device("cpu")


def ddp_setup(device: torch.device):
    """torchrun sets RANK/WORLD_SIZE/LOCAL_RANK: NCCL across GPUs, gloo across CPU processes."""
    if "RANK" not in os.environ:
        return 0, 1
    if device.type == "cuda":
        torch.cuda.set_device(device)
    torch.distributed.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return torch.distributed.get_rank(), torch.distributed.get_world_size()


def any_rank(flag: bool, device, world: int) -> bool:
    """True on every rank when it is true on one: a stop decided by one rank's clock must be taken
    by all, or the others wait forever in the next gradient all-reduce."""
    if world == 1:
        return flag
    v = torch.tensor([1.0 if flag else 0.0], device=device)
    torch.distributed.all_reduce(v, op=torch.distributed.ReduceOp.MAX)
    return bool(v.item() > 0)


def replica_spread(model, device, world: int) -> float:
    """Largest difference of any parameter between ranks (0 when DDP kept the replicas in step)."""
    if world == 1:
        return 0.0
    flat = torch.cat([p.detach().reshape(-1) for p in model.parameters()]).to(device)
    hi, lo = flat.clone(), flat.clone()
    torch.distributed.all_reduce(hi, op=torch.distributed.ReduceOp.MAX)
    torch.distributed.all_reduce(lo, op=torch.distributed.ReduceOp.MIN)
    return float((hi - lo).max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--phase", choices=["pretrain", "finetune"])
    ap.add_argument("--data", default="data", help="output folder of `python -m motus_train.data build`")
    ap.add_argument("--out", help="checkpoint to write (default: the --resume path)")
    ap.add_argument("--init", help="start from this checkpoint's weights (new optimiser, new phase)")
    ap.add_argument("--resume", help="continue this checkpoint (architecture, optimiser, step, phase)")
    ap.add_argument("--size", choices=["default", "paper", "tiny"], default="default")
    ap.add_argument("--steps", type=int, default=100000, help="stop after this many steps")
    ap.add_argument("--minutes", type=float, default=0, help="stop after this wall time (0 = no limit)")
    ap.add_argument("--total-steps", type=int, default=3000, help="length of the LR schedule")
    ap.add_argument("--lr", type=float, default=4e-4)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--tokens", type=int, default=2400, help="frames per batch (batch = tokens / window)")
    ap.add_argument("--min-frames", type=int, default=30)
    ap.add_argument("--max-frames", type=int, default=300)
    ap.add_argument("--prior-mix", type=float, default=0.25, help="finetune: share of motion-only batches")
    ap.add_argument("--ema", type=float, default=0.995)
    ap.add_argument("--w-vel", type=float, default=0.1, help="velocity loss weight (MMoFusion: 0.1)")
    ap.add_argument("--w-acc", type=float, default=0.01, help="acceleration loss weight (MMoFusion: 0.01)")
    # 1 thread by default: on a shared, oversubscribed 2-core machine a 2-thread step measured
    # ~10x more CPU time (OpenMP barrier spinning while the other thread is descheduled).
    ap.add_argument("--w-pos", type=float, default=0.0,
                    help="forward-kinematics joint position loss weight (decimetres, L1; 0 = off, as MMoFusion)")
    ap.add_argument("--w-pvel", type=float, default=0.0, help="joint position velocity loss weight")
    ap.add_argument("--w-speed-cap", type=float, default=0.0,
                    help="weight of a hinge on joint speeds beyond the fastest the window's capture moves (losses.py)")
    ap.add_argument("--speed-cap-margin", type=float, default=1.0,
                    help="with --w-speed-cap: the ceiling is this many times the window capture's fastest")
    ap.add_argument("--speed-cap-scope", choices=("window", "identity"), default="window",
                    help="with --w-speed-cap: 'identity' raises each window's ceiling to its speaker's joint-speed "
                         "quantile (--speed-cap-quantile) over all of that speaker's training capture")
    ap.add_argument("--speed-cap-quantile", type=float, default=0.999,
                    help="with --speed-cap-scope identity: the quantile of the speaker's joint speeds (0.5 to 1)")
    ap.add_argument("--w-speed-hist", type=float, default=0.0,
                    help="weight of the distance between the predicted and captured joint-speed distributions "
                         "(1-D Wasserstein per joint, at t <= --speed-hist-t-max; losses.py)")
    ap.add_argument("--speed-hist-t-max", type=int, default=150,
                    help="with --w-speed-hist: the noisiest step it applies at (x0 predictions there are near "
                         "what the sampler publishes)")
    ap.add_argument("--speed-hist-smooth", type=float, default=0.0, metavar="SIGMA",
                    help="with --w-speed-hist: low-pass the prediction by a Gaussian of SIGMA frames before "
                         "measuring its speeds (1 ~ the runtime's 4 Hz output filter; 0 = raw)")
    ap.add_argument("--speed-hist-joints", choices=("all", "eval"), default="all",
                    help="with --w-speed-hist: every joint, or the evaluator's 11 spine and arm joints (fgd.EVAL_BONES)")
    ap.add_argument("--speed-hist-group", choices=("batch", "identity"), default="batch",
                    help="with --w-speed-hist: one distribution pooled over the batch, or one per speaker "
                         "(each speaker's windows matched to that speaker's capture)")
    ap.add_argument("--speed-hist-speakers", default=None, metavar="NAME[,NAME]",
                    help="with --w-speed-hist: only these identities' windows (default: every window)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--save-every", type=int, default=100)
    ap.add_argument("--eval-every", type=int, default=100)
    # --log-file, not --log: torchrun would take "--log" for an abbreviation of its own --log-dir
    ap.add_argument("--log-file", "--log", dest="log", help="JSON-lines log (default: beside the checkpoint, <out> with .jsonl; runs with the same "
                         "checkpoint name in different folders keep their own logs)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speech-dropout", type=float, default=0.0,
                    help="finetune: share of paired windows with speech and style both dropped (for uncond speech)")
    ap.add_argument("--keep-stats", action="store_true",
                    help="with --init: keep that checkpoint's normalisation statistics instead of "
                         "recomputing them (a data fix that moves a column's statistics would "
                         "otherwise change what every trained weight sees)")
    ap.add_argument("--gain-aug", type=float, default=0.0, metavar="DB",
                    help="finetune: play each paired window's speech at a random gain within +-DB "
                         "(0 = off), so the model does not read the microphone level as a cue")
    ap.add_argument("--tempo-aug", type=float, default=0.0, metavar="FRAC",
                    help="finetune: each paired window is a span (1 +- FRAC) times as long, speech "
                         "features and motion stretched together to the window (0 = off; e.g. 0.1)")
    ap.add_argument("--val-tail", type=float, default=0.0, metavar="FRAC",
                    help="hold out the last FRAC of every paired take (e.g. 0.2) and train on the rest, "
                         "instead of holding out whole takes (0 = by take, as the data build split it)")
    ap.add_argument("--mirror-paired", action="store_true",
                    help="add a mirrored copy of every paired take that has none (augmentation)")
    ap.add_argument("--prediction", choices=["x0", "v"],
                    help="what the network outputs (default: the checkpoint's, else x0 as MMoFusion); with --init "
                         "from an x0 checkpoint, v starts from the same x0 estimate (output layer negated)")
    ap.add_argument("--detail-taps", type=int, default=None,
                    help="add the detail path (odd taps, e.g. 5; config detail_taps): with --init it starts as a "
                         "no-op on the checkpoint's weights (default: the checkpoint's, else none)")
    ap.add_argument("--distill", metavar="TEACHER",
                    help="guidance distillation: train toward this model's guided x0 (.pt or .safetensors; "
                         "its statistics are kept), so the result samples at guidance 1 with one pass per step; "
                         "with --step-distill, toward its multi-step DDIM result")
    ap.add_argument("--distill-guidance", type=float, default=None,
                    help="the teacher's ω to distil (default: the teacher file's offline guidance)")
    ap.add_argument("--step-distill", type=int, default=None, metavar="N",
                    help="with --distill: progressive distillation of the sampler; the student learns to do in N DDIM "
                         "steps what the teacher does in 2N (K N with --step-distill-substeps; its guided passes, "
                         "ω 1 allowed); the checkpoint's offline and live steps become N")
    ap.add_argument("--step-distill-substeps", type=int, default=2, metavar="K",
                    help="with --step-distill: teacher DDIM steps per student step (2, as the paper; K = KN-step "
                         "teacher in one round, at K teacher passes per training step)")
    ap.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto",
                    help="auto: CUDA when present (one GPU per torchrun process), else CPU")
    args = ap.parse_args(argv)
    if not 0.5 <= args.speed_cap_quantile <= 1.0:
        ap.error(f"--speed-cap-quantile {args.speed_cap_quantile}: expected 0.5 to 1")
    device = pick_device(args.device)
    rank, world = ddp_setup(device)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed + rank)

    if not 0.0 <= args.gain_aug <= 30.0:
        ap.error(f"--gain-aug {args.gain_aug}: expected 0 (off) to 30 dB")
    if not 0.0 <= args.tempo_aug <= 0.3:
        ap.error(f"--tempo-aug {args.tempo_aug}: expected 0 (off) to 0.3")
    if not 0.0 <= args.val_tail < 0.5:
        ap.error(f"--val-tail {args.val_tail}: expected 0 (off) to below 0.5")
    ckpt = None
    if args.resume:
        ckpt = torch.load(args.resume, map_location="cpu", weights_only=False)
        phase, out = ckpt["phase"], args.out or args.resume
    else:
        if not args.phase or not args.out:
            ap.error("--phase and --out are needed unless --resume is given")
        phase, out = args.phase, args.out
        if args.init:
            ckpt = load_init(args.init)

    data = corpus.load(args.data)
    if args.val_tail:
        data = corpus.split_tails(data, args.val_tail)
    switch_to_v = add_detail = False
    if ckpt is not None:
        cfg = MotusConfig.from_dict(ckpt["config"])
        stats = ckpt["stats"]
        if args.detail_taps is not None and args.detail_taps != cfg.detail_taps:
            if args.resume or cfg.detail_taps:
                ap.error("--detail-taps can only be added to a checkpoint without it, with --init")
            add_detail, cfg.detail_taps = True, args.detail_taps
        if args.prediction and args.prediction != cfg.prediction:
            if args.resume:
                ap.error("--prediction cannot change on --resume (use --init)")
            switch_to_v = cfg.prediction == "x0" and args.prediction == "v"
            cfg.prediction = args.prediction
    else:
        size = {"default": default_config, "paper": paper_config, "tiny": tiny_config}[args.size]
        cfg = size(emotions=data.emotions, identities=data.identities, max_frames=args.max_frames,
                   features_version=data.features_version, skeleton_version=data.skeleton_version)
        if args.prediction:
            cfg.prediction = args.prediction
        if args.detail_taps:
            cfg.detail_taps = args.detail_taps
        stats = compute_stats(data.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
    if phase == "finetune" and not any(c.audio is not None for c in data.train):
        print("error: fine-tuning needs paired clips with speech features; the data has none", file=sys.stderr)
        return 1
    # Starting a new phase from another run's weights: statistics over this corpus (the motion
    # columns are dominated by the same capture, so pretrained weights stay valid; audio stats
    # only exist once paired data is seen).
    if args.init and not args.resume and not args.keep_stats:
        stats = compute_stats(data.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
        if phase == "finetune":
            fresh = compute_stats([c for c in data.train if c.audio is not None], cfg.rep_dim,
                                  np.asarray(cfg.column_part), cfg.audio_dim)
            stats["audio_mean"], stats["audio_std"] = fresh["audio_mean"], fresh["audio_std"]
    if phase == "finetune" and not np.any(np.asarray(stats["audio_std"]) != 1.0):
        stats = dict(stats)
        fresh = compute_stats([c for c in data.train if c.audio is not None], cfg.rep_dim,
                              np.asarray(cfg.column_part), cfg.audio_dim)
        stats["audio_mean"], stats["audio_std"] = fresh["audio_mean"], fresh["audio_std"]

    distill = None
    spec = dict(ckpt.get("info", {}).get("distill", {})) if args.resume and ckpt is not None else {}
    if args.distill:
        spec = {"teacher": args.distill}
    if args.distill_guidance is not None:
        spec["guidance"] = args.distill_guidance
    if args.step_distill is not None:
        if not spec:
            ap.error("--step-distill needs --distill TEACHER (the model whose K x N steps the student learns)")
        if not 1 <= args.step_distill <= 500:
            ap.error(f"--step-distill {args.step_distill}: expected 1 to 500 student steps")
        if not 2 <= args.step_distill_substeps <= 16:
            ap.error(f"--step-distill-substeps {args.step_distill_substeps}: expected 2 to 16")
        spec["steps"], spec["substeps"] = args.step_distill, args.step_distill_substeps
    if spec:
        if phase != "finetune":
            ap.error("--distill distils a speech-driven model: it needs --phase finetune")
        try:
            tck = load_init(spec["teacher"])
        except (OSError, RuntimeError, ValueError) as e:
            ap.error(f"--distill {spec['teacher']}: cannot read the teacher ({e})")
        tcfg = MotusConfig.from_dict(tck["config"])
        if (tcfg.rep_dim, tcfg.audio_dim) != (cfg.rep_dim, cfg.audio_dim):
            ap.error(f"--distill {spec['teacher']}: teacher's rep/audio widths {tcfg.rep_dim}/{tcfg.audio_dim} "
                     f"differ from the student's {cfg.rep_dim}/{cfg.audio_dim}")
        spec.setdefault("guidance", tcfg.guidance)
        spec["uncond"] = tcfg.uncond
        if "steps" in spec and not 1.0 <= spec["guidance"] <= 20.0:
            ap.error(f"--distill-guidance {spec['guidance']}: expected 1 to 20")
        if "steps" not in spec and not 1.0 < spec["guidance"] <= 20.0:
            ap.error(f"--distill-guidance {spec['guidance']}: expected above 1 (1 needs no distilling) up to 20")
        teacher = MMoFusion(tcfg)
        teacher.load_state_dict(tck.get("ema", tck["model"]))
        teacher.eval().to(device)
        for p_ in teacher.parameters():
            p_.requires_grad_(False)
        if "steps" in spec:
            distill = StepDistill(teacher, float(spec["guidance"]), spec["uncond"], steps=int(spec["steps"]),
                                  substeps=int(spec.get("substeps", 2)),
                                  alphas_cumprod=Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s).alphas_cumprod,
                                  col_part=np.asarray(cfg.column_part))
            cfg.offline_steps = cfg.live_steps = int(spec["steps"])   # the student is trained on that grid only
        else:
            distill = Distill(teacher, float(spec["guidance"]), spec["uncond"])
        # The targets are in the teacher's normalised units, and the student runs unguided.
        stats = tck["stats"]
        cfg.guidance, cfg.live_guidance, cfg.uncond = 1.0, -1.0, tcfg.uncond
        if rank == 0:
            what = (f"{spec.get('substeps', 2) * spec['steps']} steps into {spec['steps']}, " if "steps" in spec
                    else "")
            print(f"distilling {spec['teacher']}: {what}guidance {spec['guidance']} (uncond {spec['uncond']})",
                  flush=True)

    try:
        cfg.validate()
    except ValueError as e:
        ap.error(str(e))
    model = MMoFusion(cfg)

    def load_weights(m, sd):
        # A new detail path keeps its no-op initialisation; every other weight must be there.
        missing, unexpected = m.load_state_dict(sd, strict=not add_detail)
        if add_detail and (unexpected or any(not k.startswith("detail_") for k in missing)):
            raise RuntimeError(f"checkpoint layout mismatch: missing {missing}, unexpected {unexpected}")

    if ckpt is not None:
        load_weights(model, ckpt["model"])
        if switch_to_v:
            x0_to_v_init(model)
    model.to(device)
    ema = copy.deepcopy(model)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=0.01)
    step, elapsed0 = 0, 0.0
    if ckpt is not None:
        load_weights(ema, ckpt.get("ema", ckpt["model"]))
        if switch_to_v:
            x0_to_v_init(ema)
        if args.resume:
            opt.load_state_dict(ckpt["opt"])
            step, elapsed0 = ckpt["step"], ckpt.get("info", {}).get("train_seconds", 0.0)
    for p in ema.parameters():
        p.requires_grad_(False)
    ddp_model = model
    if world > 1:
        ddp_model = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None)

    if args.mirror_paired:
        n0 = len(data.train)
        data.train = add_mirrored(data.train)
        if rank == 0:
            print(f"mirrored {len(data.train) - n0} paired takes", flush=True)
    motion_only = [c for c in data.train]  # every capture is motion for the prior (speech dropped)
    paired = [c for c in data.train if c.audio is not None]
    col_part = np.asarray(cfg.column_part)
    prior = WindowSampler(motion_only, stats, col_part, min_frames=args.min_frames, max_frames=args.max_frames,
                          tokens_per_batch=args.tokens, speech=False, style_dropout=cfg.style_dropout,
                          seed=args.seed * 1000 + rank + step)
    speech = None
    if phase == "finetune":
        speech = WindowSampler(paired, stats, col_part, min_frames=args.min_frames, max_frames=args.max_frames,
                               tokens_per_batch=args.tokens, speech=True, style_dropout=cfg.style_dropout,
                               masks=MaskSettings(known_p=0.4), seed=args.seed * 1000 + 7 + rank + step,
                               speech_dropout=args.speech_dropout, gain_db=args.gain_aug, tempo=args.tempo_aug)
    val = [c for c in data.val if (c.audio is not None) == (phase == "finetune")] or data.val
    vs = WindowSampler(val, stats, col_part, min_frames=args.min_frames, max_frames=args.max_frames,
                       tokens_per_batch=args.tokens, speech=phase == "finetune", style_dropout=0.0,
                       masks=MaskSettings(part_mask_p=0, time_mask_p=0, known_p=0, downsample_p=0), seed=99)
    val_batches = [to_torch(vs.batch(frames=f), device) for f in (45, 120, 300) if f <= max(c.frames for c in val)]

    schedule = Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s)
    log_path = Path(args.log or Path(out).with_suffix(".jsonl"))
    if rank == 0:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        print(f"{phase}: {count_params(model)} params, {len(data.train)} train clips "
              f"({sum(c.frames for c in data.train) / 1800:.1f} min), {len(paired)} paired, "
              f"{len(data.val)} val clips; {world} process(es) on {device}; log {log_path}", flush=True)
    logf = open(log_path, "a") if rank == 0 else None

    def save(tag=""):
        if rank != 0:
            return
        info = {"phase": phase, "step": step, "train_seconds": elapsed0 + time.time() - t0,
                "threads": args.threads, "data": data.summary(), "device": str(device), "world": world,
                "val_tail": args.val_tail, "tempo_aug": args.tempo_aug, "gain_aug": args.gain_aug}
        if spec:
            info["distill"] = spec
        if ckpt is not None and "widened" in ckpt.get("info", {}):   # grown by motus_train.widen: say so
            info["widened"] = ckpt["info"]["widened"]
        if args.w_speed_hist > 0:
            info["speed_hist"] = {"weight": args.w_speed_hist, "t_max": args.speed_hist_t_max,
                                  "smooth_sigma": args.speed_hist_smooth, "joints": args.speed_hist_joints,
                                  "group": args.speed_hist_group, "speakers": args.speed_hist_speakers}
        if args.w_speed_cap > 0:
            info["speed_cap"] = {"weight": args.w_speed_cap, "margin": args.speed_cap_margin,
                                 "scope": args.speed_cap_scope, "quantile": args.speed_cap_quantile}
        tmp = Path(out).with_suffix(".tmp")
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        cpu = lambda sd: {k: v.detach().cpu() for k, v in sd.items()}
        torch.save({"model": cpu(model.state_dict()), "ema": cpu(ema.state_dict()), "opt": opt.state_dict(),
                    "config": cfg.to_dict(), "step": step, "phase": phase, "stats": stats, "info": info}, tmp)
        os.replace(tmp, out)

    pos_loss = None
    if args.w_pos > 0 or args.w_pvel > 0 or args.w_speed_cap > 0 or args.w_speed_hist > 0:
        id_cap = None
        if args.w_speed_cap > 0 and args.speed_cap_scope == "identity":
            id_cap = identity_speed_ceilings(data.train, len(data.identities), args.speed_cap_quantile)
            if rank == 0:
                hands = [sk.canonical().index(n) for n in ("LeftHand", "RightHand")]
                print("speed ceilings (hands, m/s): " + ", ".join(
                    f"{name} {3.0 * float(id_cap[i, hands].max()):.2f}" for i, name in enumerate(data.identities)
                    if torch.isfinite(id_cap[i]).all()), flush=True)
        hist_ids = None
        if args.speed_hist_speakers:
            names = [n.strip() for n in args.speed_hist_speakers.split(",") if n.strip()]
            unknown = [n for n in names if n not in data.identities]
            if unknown:
                raise SystemExit(f"--speed-hist-speakers: unknown identity {', '.join(unknown)} "
                                 f"(the data has {', '.join(data.identities)})")
            hist_ids = [data.identities.index(n) for n in names]
        pos_loss = PositionLoss(stats["motion_mean"], stats["motion_std"], args.w_pos, args.w_pvel, args.w_speed_cap,
                                args.speed_cap_margin, identity_cap=id_cap, w_speed_hist=args.w_speed_hist,
                                speed_hist_t_max=args.speed_hist_t_max, speed_hist_sigma=args.speed_hist_smooth,
                                speed_hist_joints=None if args.speed_hist_joints == "all" else
                                [sk.canonical().index(n) for n in EVAL_BONES],
                                speed_hist_group=args.speed_hist_group, speed_hist_identities=hist_ids)
    t0 = time.time()
    model.train()
    run_steps = 0
    mix = np.random.default_rng(args.seed * 7919 + rank + step)
    while run_steps < args.steps:
        if any_rank(bool(args.minutes and time.time() - t0 > args.minutes * 60), device, world):
            break
        for g in opt.param_groups:
            g["lr"] = lr_at(step, args.lr, args.warmup, args.total_steps)
        use_speech = speech is not None and mix.random() >= args.prior_mix
        b = to_torch((speech if use_speech else prior).batch(), device)
        loss, parts = step_loss(ddp_model, schedule, b, w_vel=args.w_vel, w_acc=args.w_acc, pos_loss=pos_loss,
                                distill=distill)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        gnorm = float(torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0))
        opt.step()
        step += 1
        run_steps += 1
        decay = min(args.ema, (1 + step) / (10 + step))
        with torch.no_grad():
            for pe, pm in zip(ema.parameters(), model.parameters()):
                pe.mul_(decay).add_(pm, alpha=1 - decay)
        if rank == 0:
            rec = {"step": step, "phase": phase, "loss": float(loss.detach()), **parts, "gnorm": gnorm,
                   "frames": int(b["x0"].shape[1]), "batch": int(b["x0"].shape[0]), "speech": bool(use_speech),
                   "sec": round(time.time() - t0, 1)}
            if step % args.eval_every == 0:
                rec["val"] = validate(ema, schedule, val_batches, distill)
                print(json.dumps(rec), flush=True)
            logf.write(json.dumps(rec) + "\n")
            logf.flush()
            if step % args.save_every == 0:
                save()
    spread = replica_spread(model, device, world)
    if rank == 0:
        final = validate(ema, schedule, val_batches, distill)
        rec = {"step": step, "final_val": final, "sec": round(time.time() - t0, 1), "world": world,
               "replica_spread": spread}
        print(json.dumps(rec), flush=True)
        logf.write(json.dumps(rec) + "\n")
        save()
    if world > 1:
        # Leave together: a rank that tears gloo down while rank 0 is still validating and saving
        # can abort in gloo's threads ("terminate called without an active exception", seen in CI
        # when a wall-clock stop came before the first step).
        torch.distributed.barrier()
        torch.distributed.destroy_process_group()
    return 0


if __name__ == "__main__":
    sys.exit(main())
