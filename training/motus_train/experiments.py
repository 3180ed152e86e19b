"""Training flags of experiments that did not ship, kept runnable so their runs can be repeated
(training/HISTORY.md has each run and its figures). `train` registers them; at their defaults each
changes nothing, and the shipped recipe (training/recipes/sd8.toml) sets none of them.

- `--w-speed-hist` and its `--speed-hist-*` options: a joint-speed distribution term (sh1-sh6 after
  sd8, 2026-12-24; no variant kept every bar sd8 meets).
- `--speed-cap-margin`: the per-window speed ceiling at M times the capture's fastest (sc1-sc3
  under gd2); the shipped ceiling is the speaker's own quantile at M 1.
- `--prediction v`: v-prediction (the 128-wide network could not cancel the noise; not kept).
- `--keep-stats`: fine-tuning on a fixed corpus with the old statistics (ft10; stopped).
"""
from __future__ import annotations

import argparse

import torch

from . import skeleton as sk
from .fgd import EVAL_BONES


def add_arguments(ap: argparse.ArgumentParser) -> None:
    g = ap.add_argument_group("experiments that did not ship (motus_train/experiments.py, training/HISTORY.md)")
    g.add_argument("--speed-cap-margin", type=float, default=1.0,
                   help="with --w-speed-cap: the ceiling is this many times the window capture's fastest")
    g.add_argument("--w-speed-hist", type=float, default=0.0,
                   help="weight of the distance between the predicted and captured joint-speed distributions "
                        "(1-D Wasserstein per joint, at t <= --speed-hist-t-max; losses.py)")
    g.add_argument("--speed-hist-t-max", type=int, default=150,
                   help="with --w-speed-hist: the noisiest step it applies at (x0 predictions there are near "
                        "what the sampler publishes)")
    g.add_argument("--speed-hist-smooth", type=float, default=0.0, metavar="SIGMA",
                   help="with --w-speed-hist: low-pass the prediction by a Gaussian of SIGMA frames before "
                        "measuring its speeds (1 ~ the runtime's 4 Hz output filter; 0 = raw)")
    g.add_argument("--speed-hist-joints", choices=("all", "eval"), default="all",
                   help="with --w-speed-hist: every joint, or the evaluator's 11 spine and arm joints (fgd.EVAL_BONES)")
    g.add_argument("--speed-hist-group", choices=("batch", "identity"), default="batch",
                   help="with --w-speed-hist: one distribution pooled over the batch, or one per speaker "
                        "(each speaker's windows matched to that speaker's capture)")
    g.add_argument("--speed-hist-speakers", default=None, metavar="NAME[,NAME]",
                   help="with --w-speed-hist: only these identities' windows (default: every window)")
    g.add_argument("--keep-stats", action="store_true",
                   help="with --init: keep that checkpoint's normalisation statistics instead of "
                        "recomputing them (a data fix that moves a column's statistics would "
                        "otherwise change what every trained weight sees)")
    g.add_argument("--prediction", choices=["x0", "v"],
                   help="what the network outputs (default: the checkpoint's, else x0 as MMoFusion); with --init "
                        "from an x0 checkpoint, v starts from the same x0 estimate (output layer negated)")


def x0_to_v_init(m) -> None:
    """Turns x0-network weights into a v-network start: x0 = sqrt(ab) x_t - sqrt(1-ab) v with v equal
    to minus the old output gives x0 = sqrt(ab) x_t + sqrt(1-ab) x0_old, exact at low noise (where
    the x0 network could not copy its input) and the old model at high noise."""
    with torch.no_grad():
        m.out.weight.neg_()
        m.out.bias.neg_()


def prediction(ap, args, cfg, resume: bool) -> bool:
    """Applies --prediction to cfg; True when a checkpoint's x0 weights are to be turned into a v
    start (x0_to_v_init). A new model just takes the setting."""
    if not args.prediction or args.prediction == cfg.prediction:
        return False
    if resume:
        ap.error("--prediction cannot change on --resume (use --init)")
    switch = cfg.prediction == "x0" and args.prediction == "v"
    cfg.prediction = args.prediction
    return switch


def speed_hist_options(args, identities: list[str]) -> dict:
    """The PositionLoss keyword arguments of --w-speed-hist and its options."""
    hist_ids = None
    if args.speed_hist_speakers:
        names = [n.strip() for n in args.speed_hist_speakers.split(",") if n.strip()]
        unknown = [n for n in names if n not in identities]
        if unknown:
            raise SystemExit(f"--speed-hist-speakers: unknown identity {', '.join(unknown)} "
                             f"(the data has {', '.join(identities)})")
        hist_ids = [identities.index(n) for n in names]
    return dict(w_speed_hist=args.w_speed_hist, speed_hist_t_max=args.speed_hist_t_max,
                speed_hist_sigma=args.speed_hist_smooth,
                speed_hist_joints=None if args.speed_hist_joints == "all" else
                [sk.canonical().index(n) for n in EVAL_BONES],
                speed_hist_group=args.speed_hist_group, speed_hist_identities=hist_ids)


def info(args) -> dict:
    """What the checkpoint records of the experiments in use."""
    if args.w_speed_hist <= 0:
        return {}
    return {"speed_hist": {"weight": args.w_speed_hist, "t_max": args.speed_hist_t_max,
                           "smooth_sigma": args.speed_hist_smooth, "joints": args.speed_hist_joints,
                           "group": args.speed_hist_group, "speakers": args.speed_hist_speakers}}
