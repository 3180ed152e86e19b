"""`motus complete` against the simple baselines on motion the model was not trained on.

Held-out motion: every 20th Bandai file (corpus_build.assign_splits) and the held-out paired
takes (corpus_build.VAL_FILES). Each file is brought to 30 fps on the canonical skeleton, written
as BVH, and given to the real CLI (build/bin/motus complete), so what is measured is what users
run. Tasks and baselines (LMM sec. 4: MIn / MP / part completion):

  fill 0.5 / 1 / 2 s   in-betweening        vs slerp between the two keyframes around the gap
  extend 1 s           prediction           vs holding the last pose
  parts P              part completion      vs the training mean pose of those parts

Metrics over the generated frames and the joints of the generated parts (parts the capture
has): MPJPE (cm, world positions by forward kinematics), foot sliding (cm/s of the toes'
horizontal speed while within 3 cm of their lowest height) where legs are generated, and FGD
(fgd_autoencoder, 2 s windows of the upper body) for whole-clip part completion, the only task
long enough for its windows.

    python -m motus_train.complete_eval --json runs/complete_eval.json [--bandai 12]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from . import fgd as fgdmod
from . import layouts
from . import metrics as M
from . import representation as R
from . import skeleton as sk
from .bvh import read_bvh, write_bvh
from .corpus_build import VAL_FILES, read_motion, resample, unpack_archive

REPO = Path(__file__).resolve().parents[2]
DATA = REPO.parent / "shared" / "data"
MOTUS = REPO / "build" / "bin" / "motus"
FPS = 30
GAPS = (0.5, 1.0, 2.0)
PART_TASKS = {"hands": ["left_hand", "right_hand"], "arms+hands": ["left_arm", "right_arm", "left_hand", "right_hand"],
              "legs": ["left_leg", "right_leg"]}


def held_out_takes(data: Path, cache: Path, bandai: int) -> list[layouts.Take]:
    takes = layouts.discover(data / "paired")
    paired = [t for t in takes if t.name in VAL_FILES and t.wav is not None]
    arch = data / "motion" / "bandai-namco.tar.xz"
    held = []
    if arch.exists():
        all_b = sorted((t for t in layouts.discover(unpack_archive(arch, cache / "bandai", print)) if t.source == "bandai"),
                       key=lambda t: t.name)
        held = [t for i, t in enumerate(all_b) if i % 20 == 10][:bandai]
    return paired + held


def positions(clip: R.Clip) -> np.ndarray:
    return R.forward_kinematics(np.asarray(clip.root), np.asarray(clip.quats))[0]   # (T, J, 3) m


def part_joints(parts: list[str], present: np.ndarray) -> list[int]:
    s = sk.canonical()
    return [j for p in parts if present[sk.PART_INDEX[p]] for j in s.bones_of(p)]


def mpjpe_cm(a: np.ndarray, b: np.ndarray, frames, joints) -> float:
    if len(frames) == 0 or len(joints) == 0:
        return float("nan")
    d = a[np.ix_(frames, joints)] - b[np.ix_(frames, joints)]
    return float(np.linalg.norm(d, axis=-1).mean() * 100)


def foot_sliding(pos: np.ndarray, frames, fps: float = FPS) -> float:
    """Mean horizontal toe speed (cm/s) on frames where the toe is within 3 cm of its lowest point."""
    s = sk.canonical()
    out = []
    for name in ("LeftToes", "RightToes"):
        j = s.index(name)
        y = pos[:, j, 1]
        v = np.zeros(len(pos))
        v[1:] = np.linalg.norm(np.diff(pos[:, j, [0, 2]], axis=0), axis=-1) * fps
        low = y < y.min() + 0.03
        sel = [f for f in frames if low[f] and f > 0]
        out += list(v[sel])
    return float(np.mean(out) * 100) if out else float("nan")


def slerp_gap(clip: R.Clip, a: int, b: int) -> R.Clip:
    """Rotations slerped and the root lerped between frames a-1 and b (the keyframes)."""
    out = R.Clip(FPS, np.array(clip.root, copy=True), np.array(clip.quats, copy=True), clip.parts.copy(), {})
    t = (np.arange(a, b) - (a - 1)) / (b - (a - 1))
    for j in range(clip.quats.shape[1]):
        sl = Slerp([0, 1], Rotation.from_quat(clip.quats[[a - 1, b], j]))
        out.quats[a:b, j] = sl(t).as_quat()
    out.root[a:b] = clip.root[a - 1] + t[:, None] * (clip.root[b] - clip.root[a - 1])
    return out


def mean_pose_parts(clip: R.Clip, parts: list[str], mean_rep: np.ndarray) -> R.Clip:
    mean = R.decode(np.repeat(mean_rep[None], 2, 0), FPS)
    out = R.Clip(FPS, np.array(clip.root, copy=True), np.array(clip.quats, copy=True), clip.parts.copy(), {})
    s = sk.canonical()
    for p in parts:
        for j in s.bones_of(p):
            if j > 0:
                out.quats[:, j] = mean.quats[0, j]
    return out


def run(args, src: Path, out: Path, extra: list[str]) -> R.Clip:
    cmd = [str(args.motus), "complete", str(src), str(out), "--seed", str(args.seed), "--threads", str(args.threads),
           *extra]
    if args.model:
        cmd += ["--model", args.model]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {r.stderr.strip()}")
    return read_bvh(out)


def evaluate_take(take, args, tmp: Path, mean_rep: np.ndarray, rows: list, fgd_sets: dict):
    gt = resample(read_motion(take))
    gt = R.Clip(FPS, np.asarray(gt.root), np.asarray(gt.quats), np.asarray(gt.parts, bool), {})
    T = len(gt.root)
    src = tmp / f"{take.name}.bvh"
    write_bvh(gt, src)
    gt = read_bvh(src)   # what the CLI reads (BVH rounding included)
    gt.parts = np.asarray(read_motion(take).parts, bool)
    P = positions(gt)
    kind = "paired" if take.wav is not None else "bandai"
    speech_modes = [("", [])] + ([("speech", ["--audio", str(take.wav)])] if take.wav is not None else [])
    all_parts = [p for p in sk.PARTS if p != "face"]

    def add(task, system, speech, frames, joints, pos, legs):
        rows.append({"file": take.name, "set": kind, "task": task, "system": system, "speech": speech,
                     "frames": len(frames), "mpjpe_cm": mpjpe_cm(pos, P, frames, joints),
                     "foot_slide_cm_s": foot_sliding(pos, frames) if legs else float("nan")})

    # In-betweening: gaps every (gap + 2 s), 1 s of kept motion at either end of the clip.
    for g in GAPS:
        n = int(round(g * FPS))
        starts = list(range(FPS, T - n - FPS, n + 2 * FPS))[:args.gaps]
        if not starts:
            continue
        frames = [f for a in starts for f in range(a, a + n)]
        joints = part_joints(all_parts, gt.parts)
        base = gt
        for a in starts:
            base = slerp_gap(base, a, a + n)
        task = f"fill {g:g} s"
        add(task, "slerp", "", frames, joints, positions(base), True)
        add(task, "reference", "", frames, joints, P, True)
        for speech, extra in speech_modes:
            fills = sum((["--fill", f"{a}f-{a + n}f"] for a in starts), [])
            c = run(args, src, tmp / "fill.bvh", fills + extra)
            add(task, "model", speech, frames, joints, positions(c), True)

    # Prediction: 1 s past a cut, cuts every 4 s after the first 2 s.
    n = FPS
    cuts = list(range(2 * FPS, T - n, 4 * FPS))[:args.gaps]
    joints = part_joints(all_parts, gt.parts)
    for cut in cuts:
        prefix = R.Clip(FPS, gt.root[:cut], gt.quats[:cut], gt.parts, {})
        psrc = tmp / "prefix.bvh"
        write_bvh(prefix, psrc)
        frames = list(range(cut, cut + n))
        hold = R.Clip(FPS, np.array(gt.root), np.array(gt.quats), gt.parts, {})
        hold.root[cut:] = gt.root[cut - 1]
        hold.quats[cut:] = gt.quats[cut - 1]
        add("extend 1 s", "hold last pose", "", frames, joints, positions(hold), True)
        add("extend 1 s", "reference", "", frames, joints, P, True)
        for speech, extra in speech_modes:
            if speech:   # the speech of the whole take, aligned to the prefix's timeline
                extra = ["--audio", str(take.wav)]
            c = run(args, psrc, tmp / "pred.bvh", ["--extend", "1"] + extra)
            Pc = np.concatenate([positions(c)[:cut + n], P[cut + n:]], 0) if len(c.root) >= cut + n else None
            if Pc is not None:
                add("extend 1 s", "model", speech, frames, joints, Pc, True)

    # Part completion over the whole clip.
    for task, parts in PART_TASKS.items():
        joints = part_joints(parts, gt.parts)
        if not joints:
            continue
        frames = list(range(T))
        legs = "left_leg" in parts
        mp = mean_pose_parts(gt, parts, mean_rep)
        add(f"parts {task}", "mean pose", "", frames, joints, positions(mp), legs)
        add(f"parts {task}", "reference", "", frames, joints, P, legs)
        fgd_key = (kind, task)
        if "left_arm" in parts:
            fgd_sets.setdefault(fgd_key, {"reference": [], "mean pose": []})
            fgd_sets[fgd_key]["reference"].append(R.encode(gt))
            fgd_sets[fgd_key]["mean pose"].append(R.encode(mp))
        for speech, extra in speech_modes:
            c = run(args, src, tmp / "parts.bvh", ["--parts", ",".join(parts)] + extra)
            add(f"parts {task}", "model", speech, frames, joints, positions(c), legs)
            if "left_arm" in parts:
                fgd_sets[fgd_key].setdefault("model" + (" +speech" if speech else ""), []).append(R.encode(c))


def summarise(rows: list, fgd: dict) -> list[dict]:
    """Frame-weighted means per (set, task, system, speech)."""
    groups = {}
    for r in rows:
        groups.setdefault((r["set"], r["task"], r["system"], r["speech"]), []).append(r)
    out = []
    for (s, task, system, speech), rs in groups.items():
        w = np.array([r["frames"] for r in rs], float)

        def wmean(k):
            v = np.array([r[k] for r in rs], float)
            ok = np.isfinite(v)
            return float((v[ok] * w[ok]).sum() / w[ok].sum()) if ok.any() else float("nan")
        name = system + (" +speech" if speech else "")
        out.append({"set": s, "task": task, "system": name, "files": len({r["file"] for r in rs}),
                    "frames": int(w.sum()), "mpjpe_cm": wmean("mpjpe_cm"), "foot_slide_cm_s": wmean("foot_slide_cm_s"),
                    "fgd": fgd.get((s, task.removeprefix("parts ")), {}).get(name, float("nan"))})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--cache", default=str(REPO / "training" / "runs" / "complete_eval"))
    ap.add_argument("--motus", default=str(MOTUS))
    ap.add_argument("--model", default="")
    ap.add_argument("--bandai", type=int, default=12, help="held-out Bandai files to use")
    ap.add_argument("--gaps", type=int, default=3, help="gaps / cuts per file and task")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0)
    args = ap.parse_args(argv)
    import torch
    from .export import load
    model_path = args.model or str(REPO / "assets" / "models" / "default.safetensors")
    _, stats, _ = load(model_path)
    ae = fgdmod.load(REPO / "assets" / "models" / "fgd_autoencoder.safetensors")
    takes = held_out_takes(Path(args.data), Path(args.cache), args.bandai)
    rows, fgd_sets = [], {}
    with tempfile.TemporaryDirectory() as td:
        for i, t in enumerate(takes):
            print(f"[{i + 1}/{len(takes)}] {t.name}", file=sys.stderr)
            evaluate_take(t, args, Path(td), stats["motion_mean"], rows, fgd_sets)
    fgd = {}
    with torch.no_grad():
        for key, systems in fgd_sets.items():
            z_ref = np.concatenate([fgdmod.latents(ae, fgdmod.eval_positions(r)) for r in systems["reference"]])
            for name, reps in systems.items():
                if name == "reference":
                    continue
                z = np.concatenate([fgdmod.latents(ae, fgdmod.eval_positions(r)) for r in reps])
                fgd.setdefault(key, {})[name] = M.frechet(z, z_ref)
    table = summarise(rows, fgd)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"summary": table, "rows": rows}, indent=1))
    print(f"{'set':7} {'task':18} {'system':22} {'files':>5} {'frames':>7} {'MPJPE cm':>9} {'slide cm/s':>10} {'FGD':>8}")
    for r in sorted(table, key=lambda r: (r["set"], r["task"], r["system"])):
        print(f"{r['set']:7} {r['task']:18} {r['system']:22} {r['files']:5d} {r['frames']:7d} {r['mpjpe_cm']:9.2f} "
              f"{r['foot_slide_cm_s']:10.2f} {r['fgd']:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
