"""Train MMoFusion: LMM masked pretraining on motion-only capture, then fine-tuning on paired speech.

  python -m motus_train.train --phase pretrain --data data --out training/checkpoints/pre.pt --minutes 20
  python -m motus_train.train --phase finetune --data data --init training/checkpoints/pre.pt \\
      --out training/checkpoints/ft.pt --minutes 20
  python -m motus_train.train --resume training/checkpoints/ft.pt --minutes 10   # continue a run
  python -m motus_train.train --recipe sd8 --stage sd8 --data D --init I --distill T --out O   # a recipe file

--recipe FILE applies a recipe (training/recipes/*.toml: the shipped one is sd8.toml) underneath
the command line: a flag given here wins. Checkpoints hold model, EMA, optimiser, config, step, phase
and normalisation statistics; --resume takes the architecture and phase from the checkpoint. Only
rank 0 logs and saves (torchrun DDP). Flags of experiments that did not ship: experiments.py.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

from . import corpus, distill as distillation, experiments, provenance, recipe
from . import skeleton as sk
from .config import MotusConfig, default_config, paper_config, tiny_config
from .diffusion import Schedule
from .distill import Distill, StepDistill  # noqa: F401  (re-exported: tests and callers import them here)
from .experiments import x0_to_v_init  # noqa: F401  (re-exported)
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


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--recipe", metavar="FILE",
                    help="apply this recipe's flags (a TOML file, or a name in training/recipes/, e.g. sd8); "
                         "flags given on the command line win")
    ap.add_argument("--stage", metavar="NAME", help="with --recipe: also apply the recipe's [stages.NAME]")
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
    ap.add_argument("--w-pos", type=float, default=0.0,
                    help="forward-kinematics joint position loss weight (decimetres, L1; 0 = off, as MMoFusion)")
    ap.add_argument("--w-pvel", type=float, default=0.0, help="joint position velocity loss weight")
    ap.add_argument("--w-speed-cap", type=float, default=0.0,
                    help="weight of a hinge on joint speeds beyond the fastest the window's capture moves (losses.py)")
    ap.add_argument("--speed-cap-scope", choices=("window", "identity"), default="window",
                    help="with --w-speed-cap: 'identity' raises each window's ceiling to its speaker's joint-speed "
                         "quantile (--speed-cap-quantile) over all of that speaker's training capture")
    ap.add_argument("--speed-cap-quantile", type=float, default=0.999,
                    help="with --speed-cap-scope identity: the quantile of the speaker's joint speeds (0.5 to 1)")
    # 1 thread by default: on a shared, oversubscribed 2-core machine a 2-thread step measured
    # ~10x more CPU time (OpenMP barrier spinning while the other thread is descheduled).
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--save-every", type=int, default=100)
    ap.add_argument("--eval-every", type=int, default=100)
    # --log-file, not --log: torchrun would take "--log" for an abbreviation of its own --log-dir
    ap.add_argument("--log-file", "--log", dest="log", help="JSON-lines log (default: beside the checkpoint, <out> with .jsonl; runs with the same "
                         "checkpoint name in different folders keep their own logs)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speech-dropout", type=float, default=0.0,
                    help="finetune: share of paired windows with speech and style both dropped (for uncond speech)")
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
    experiments.add_arguments(ap)
    return ap


def check_ranges(ap, args) -> None:
    if not 0.5 <= args.speed_cap_quantile <= 1.0:
        ap.error(f"--speed-cap-quantile {args.speed_cap_quantile}: expected 0.5 to 1")
    if not 0.0 <= args.gain_aug <= 30.0:
        ap.error(f"--gain-aug {args.gain_aug}: expected 0 (off) to 30 dB")
    if not 0.0 <= args.tempo_aug <= 0.3:
        ap.error(f"--tempo-aug {args.tempo_aug}: expected 0 (off) to 0.3")
    if not 0.0 <= args.val_tail < 0.5:
        ap.error(f"--val-tail {args.val_tail}: expected 0 (off) to below 0.5")


def starting_point(ap, args):
    """(checkpoint or None, phase, output path): --resume's, or --init's with --phase and --out."""
    ckpt = None
    if args.resume:
        ckpt = torch.load(args.resume, map_location="cpu", weights_only=False)
        return ckpt, ckpt["phase"], args.out or args.resume
    if not args.phase or not args.out:
        ap.error("--phase and --out are needed unless --resume is given")
    if args.init:
        ckpt = load_init(args.init)
    return ckpt, args.phase, args.out


def model_config(ap, args, ckpt, data):
    """(config, statistics, add_detail, switch_to_v): the checkpoint's, with a detail path or another
    prediction added where asked, or a new model of --size with statistics over this corpus."""
    switch_to_v = add_detail = False
    if ckpt is not None:
        cfg = MotusConfig.from_dict(ckpt["config"])
        stats = ckpt["stats"]
        if args.detail_taps is not None and args.detail_taps != cfg.detail_taps:
            if args.resume or cfg.detail_taps:
                ap.error("--detail-taps can only be added to a checkpoint without it, with --init")
            add_detail, cfg.detail_taps = True, args.detail_taps
        switch_to_v = experiments.prediction(ap, args, cfg, resume=bool(args.resume))
    else:
        size = {"default": default_config, "paper": paper_config, "tiny": tiny_config}[args.size]
        cfg = size(emotions=data.emotions, identities=data.identities, max_frames=args.max_frames,
                   features_version=data.features_version, skeleton_version=data.skeleton_version)
        experiments.prediction(ap, args, cfg, resume=False)
        if args.detail_taps:
            cfg.detail_taps = args.detail_taps
        stats = compute_stats(data.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
    return cfg, stats, add_detail, switch_to_v


def phase_stats(args, phase, cfg, stats, data) -> dict:
    """Statistics for a new phase started from another run's weights: over this corpus (the motion
    columns are dominated by the same capture, so pretrained weights stay valid), and speech
    statistics once paired data is seen (a prior has none)."""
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
    return stats


def build_model(args, cfg, ckpt, add_detail: bool, switch_to_v: bool, device):
    """(model, EMA copy, optimiser, step, seconds trained so far): new, or the checkpoint's weights
    (and on --resume its optimiser and step)."""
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
    return model, ema, opt, step, elapsed0


def samplers(args, phase, data, stats, cfg, rank, step, device):
    """(motion-prior sampler, speech sampler or None, validation batches, number of paired clips)."""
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
    return prior, speech, val_batches, len(paired)


def position_loss(args, data, stats, rank):
    """The forward-kinematics losses (positions, their velocity, the speed ceiling), or None."""
    if not (args.w_pos > 0 or args.w_pvel > 0 or args.w_speed_cap > 0 or args.w_speed_hist > 0):
        return None
    id_cap = None
    if args.w_speed_cap > 0 and args.speed_cap_scope == "identity":
        id_cap = identity_speed_ceilings(data.train, len(data.identities), args.speed_cap_quantile)
        if rank == 0:
            hands = [sk.canonical().index(n) for n in ("LeftHand", "RightHand")]
            print("speed ceilings (hands, m/s): " + ", ".join(
                f"{name} {3.0 * float(id_cap[i, hands].max()):.2f}" for i, name in enumerate(data.identities)
                if torch.isfinite(id_cap[i]).all()), flush=True)
    return PositionLoss(stats["motion_mean"], stats["motion_std"], args.w_pos, args.w_pvel, args.w_speed_cap,
                        args.speed_cap_margin, identity_cap=id_cap,
                        **experiments.speed_hist_options(args, data.identities))


def checkpoint_info(args, phase, step, seconds, data, device, world, spec, ckpt) -> dict:
    info = {"phase": phase, "step": step, "train_seconds": seconds,
            "threads": args.threads, "data": data.summary(), "device": str(device), "world": world,
            "val_tail": args.val_tail, "tempo_aug": args.tempo_aug, "gain_aug": args.gain_aug}
    if spec:
        info["distill"] = spec
    if ckpt is not None and "widened" in ckpt.get("info", {}):   # grown by motus_train.widen: say so
        info["widened"] = ckpt["info"]["widened"]
    info.update(experiments.info(args))
    if args.w_speed_cap > 0:
        info["speed_cap"] = {"weight": args.w_speed_cap, "margin": args.speed_cap_margin,
                             "scope": args.speed_cap_scope, "quantile": args.speed_cap_quantile}
    if args.recipe:   # the keys gpu_run's recipe.json gives the exported file too
        info["recipe_file"], info["recipe_stage"] = args.recipe, args.stage
    return info


def main(argv=None) -> int:
    ap = build_parser()
    args = recipe.parse_args(ap, argv)
    check_ranges(ap, args)
    device = pick_device(args.device)
    rank, world = ddp_setup(device)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed + rank)
    ckpt, phase, out = starting_point(ap, args)

    data = corpus.load(args.data)
    if args.val_tail:
        data = corpus.split_tails(data, args.val_tail)
    cfg, stats, add_detail, switch_to_v = model_config(ap, args, ckpt, data)
    if phase == "finetune" and not any(c.audio is not None for c in data.train):
        print("error: fine-tuning needs paired clips with speech features; the data has none", file=sys.stderr)
        return 1
    stats = phase_stats(args, phase, cfg, stats, data)
    distill, spec = None, distillation.spec_from(ap, args, ckpt)
    if spec:   # the teacher is built before the student: the order of their random initialisations
        distill, stats = distillation.setup(ap, spec, phase, cfg, device, rank)
    try:
        cfg.validate()
    except ValueError as e:
        ap.error(str(e))

    model, ema, opt, step, elapsed0 = build_model(args, cfg, ckpt, add_detail, switch_to_v, device)
    ddp_model = model
    if world > 1:
        ddp_model = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None)

    if args.mirror_paired:
        n0 = len(data.train)
        data.train = add_mirrored(data.train)
        if rank == 0:
            print(f"mirrored {len(data.train) - n0} paired takes", flush=True)
    prior, speech, val_batches, n_paired = samplers(args, phase, data, stats, cfg, rank, step, device)
    # What this model has seen, for the cross-validation's refusal (provenance.py): this corpus's
    # takes and its ancestors' records (a resumed checkpoint's already holds its teacher's).
    ancestors = []
    if ckpt is not None:
        ancestors.append(("resume" if args.resume else "init", args.resume or args.init, ckpt.get("info")))
    if spec and (args.distill or not args.resume):
        ancestors.append(("teacher", spec["teacher"], provenance.file_info(spec["teacher"])))
    prov = provenance.record(data, ancestors)

    schedule = Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s)
    log_path = Path(args.log or Path(out).with_suffix(".jsonl"))
    if rank == 0:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        print(f"{phase}: {count_params(model)} params, {len(data.train)} train clips "
              f"({sum(c.frames for c in data.train) / 1800:.1f} min), {n_paired} paired, "
              f"{len(data.val)} val clips; {world} process(es) on {device}; log {log_path}", flush=True)
    logf = open(log_path, "a") if rank == 0 else None

    def save():
        if rank != 0:
            return
        info = checkpoint_info(args, phase, step, elapsed0 + time.time() - t0, data, device, world, spec, ckpt)
        info["provenance"] = prov
        tmp = Path(out).with_suffix(".tmp")
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        cpu = lambda sd: {k: v.detach().cpu() for k, v in sd.items()}
        torch.save({"model": cpu(model.state_dict()), "ema": cpu(ema.state_dict()), "opt": opt.state_dict(),
                    "config": cfg.to_dict(), "step": step, "phase": phase, "stats": stats, "info": info}, tmp)
        os.replace(tmp, out)

    pos_loss = position_loss(args, data, stats, rank)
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
