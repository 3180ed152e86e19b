"""Sampler steps vs quality on the held-out paired takes: gesture speed and BeatAlign per sampler
(DDIM / DDPM) and step count, for choosing the runtime's default steps (issue 5's question).

  python -m motus_train.steps_table --model assets/models/default.safetensors --json out.json \\
      --steps 1000 50 25 10 --frames 300

Motion comes from the runtime's offline path (eval.generate: what `motus render` publishes).
Each held-out take is cut to its first --frames frames (one window: a 1000-step DDPM over whole
takes costs hours on 2 CPU cores); the model is scored against that excerpt of the ground truth
with the metrics of eval.py. Same seed for every row.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from . import fgd as fgdmod
from . import metrics as M
from .eval import DEFAULT_CORPUS, DEFAULT_FGD, REPO, generate, load_corpus


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--json", required=True)
    ap.add_argument("--corpus", default=str(DEFAULT_CORPUS))
    ap.add_argument("--fgd", default=str(DEFAULT_FGD))
    ap.add_argument("--steps", type=int, nargs="+", default=[1000, 50, 25, 10])
    ap.add_argument("--samplers", nargs="+", default=["ddim", "ddpm"], choices=["ddim", "ddpm"])
    ap.add_argument("--guidance", type=float, nargs="+", default=None, help="default: the model's")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--uncond", nargs="+", default=None, choices=["style", "speech"], help="default: the model's")
    ap.add_argument("--smooth", type=float, default=None, help="output low-pass, Hz (default: the model's; 0 = off)")
    ap.add_argument("--split", choices=["val", "train"], default="val",
                    help="val: the held-out takes (report); train: the paired training takes (to choose settings "
                         "without looking at the held-out ones; mirrored copies skipped)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    from .export import load
    from .native import load_native
    model, stats, _ = load(args.model)
    ae = fgdmod.load(args.fgd)
    feat = load_native("features")
    corpus = load_corpus(args.corpus)
    clips = [c for c in (corpus.val if args.split == "val" else corpus.train)
             if c.audio is not None and "_mirror" not in c.name]
    if not clips:
        print(f"error: {args.corpus}: no {args.split} paired takes", file=sys.stderr)
        return 1
    refs = []
    for c in clips:
        n = min(args.frames, c.frames)
        wav = REPO.parent / "shared" / "data" / f"paired/{c.source}" / (c.name + ".wav")
        audio = np.asarray(feat.load_audio(str(wav)), np.float32)
        onsets = M.audio_onsets(audio)
        refs.append((c, n, fgdmod.eval_positions(c.rep[:n]), onsets[onsets < n / 30.0], audio[: n * 16000 // 30]))
    rows = []
    hz = model.cfg.smooth_hz if args.smooth is None else args.smooth
    for uncond, w in [(u, w) for u in (args.uncond or [model.cfg.uncond]) for w in (args.guidance or [model.cfg.guidance])]:
        for kind in args.samplers:
            for steps in args.steps:
                per = {}
                t0 = time.time()
                for c, n, ref, onsets, audio in refs:
                    # The runtime's offline path (eval.generate), its low-pass included.
                    rep = generate(args.model, audio, steps, w, kind, args.seed, 0, c.identity, uncond, hz, args.threads)[:n]
                    pos = fgdmod.eval_positions(rep)
                    per[c.name] = {"speed_ratio": M.speed_ratio(pos, ref), "hand_acc_p99": M.hand_acc_p99(pos),
                                   "beat_align": M.beat_align(M.motion_beats(pos), onsets),
                                   "fgd": M.frechet(fgdmod.latents(ae, pos), fgdmod.latents(ae, ref))}
                row = {"sampler": kind, "steps": steps, "guidance": w, "uncond": uncond, "seconds": round(time.time() - t0, 1),
                       "smooth_hz": hz,
                       **{m: float(np.mean([v[m] for v in per.values()])) for m in ("speed_ratio", "beat_align", "fgd", "hand_acc_p99")},
                       "clips": per}
                rows.append(row)
                each = " ".join(f"{v['speed_ratio']:.2f}" for v in per.values())
                print(f"{kind:>5} {steps:>5} w={w:<4} uncond={uncond:<6} speed {row['speed_ratio']:.3f} ({each})"
                      f"  beat_align {row['beat_align']:.3f}  fgd {row['fgd']:.1f}  hand acc p99 {row['hand_acc_p99']:.0f}  ({row['seconds']} s)", flush=True)
    gt = {c.name: M.beat_align(M.motion_beats(ref), onsets) for c, n, ref, onsets in refs}
    out = {"rows": rows, "reference_beat_align": gt, "frames": args.frames, "seed": args.seed, "split": args.split,
           "clips": [c.name for c, *_ in refs]}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
