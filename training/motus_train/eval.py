"""Evaluate a model and three baselines on one clip (or every held-out paired clip).

  python -m motus_train.eval --model M.safetensors --audio A.wav --reference R --reference-format bvh --json out.json
  python -m motus_train.eval --model M.safetensors --heldout --json table.json     # held-out paired takes
  python -m motus_train.eval --train-fgd --out assets/models/fgd_autoencoder.safetensors

Systems: `model` (generated here through the runtime's offline path, runtime/stream/render_offline.h,
so it is what `motus render` publishes; or read from --generated, as `motus eval` passes it),
`mean_pose` (the training mean, constant), `random_clip` (a random other real paired take),
`nearest_neighbour` (for each 2 s window of the speech, the training motion whose speech
features are closest, cross-faded). Metrics (metrics.py, fgd.py): fgd, beat_align, diversity,
l1_div, speed_ratio (mean joint speed over the reference's). The JSON holds one object per
system, plus `reference` (the ground truth's own beat_align / l1_div / diversity) and `settings`.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from .audio_gain import apply_gain
from . import fgd as fgdmod
from . import native
from . import metrics as M
from . import representation as R

REPO = Path(__file__).resolve().parents[2]
DEFAULT_FGD = REPO / "assets" / "models" / "fgd_autoencoder.safetensors"
DEFAULT_CORPUS = REPO / "training" / "runs" / "cache3"   # corpus_build --shards (fixed readers)
DEFAULT_SRC = REPO.parent / "shared" / "data"
FORMATS = ("zeggs9", "bvh", "beat2")
SYSTEMS = ("model", "mean_pose", "random_clip", "nearest_neighbour")
COLUMNS = ("fgd", "beat_align", "diversity", "l1_div", "speed_ratio", "hand_acc_p99", "acc_ratio", "jerk_ratio",
           "speed_hellinger", "speed_follow")


class EvalError(Exception):
    pass


def finite_json(x):
    """x with every NaN or infinite float as None: a figure that is undefined (speed_follow under
    6 s, FGD of a single latent) is null in the JSON, which every JSON reader takes; NaN is not JSON."""
    if isinstance(x, dict):
        return {k: finite_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_json(v) for v in x]
    if isinstance(x, (float, np.floating)) and not np.isfinite(x):
        return None
    return x


def read_reference(path: str, fmt: str) -> np.ndarray:
    """Reference motion -> (T, REP_DIM) representation at 30 fps."""
    from . import importers
    from .corpus_build import resample
    p = Path(path)
    if not p.exists():
        raise EvalError(f"{path}: no such file")
    try:
        clip = {"bvh": importers.read_bvh if hasattr(importers, "read_bvh") else None,
                "zeggs9": importers.read_zeggs9_npy, "beat2": importers.read_smplx_npz}[fmt]
        if clip is None:
            from .bvh import read_bvh as clip
        return R.encode(resample(clip(p))).astype(np.float32)
    except EvalError:
        raise
    except Exception as e:
        raise EvalError(f"{path}: cannot read as {fmt}: {e}") from e


def baseline_crossfade(windows: list[np.ndarray], starts: list[int], total: int, overlap: int) -> np.ndarray:
    """Linear cross-fade of the nearest-neighbour baseline's retrieved windows (only the baseline
    uses it: the model's motion comes from the runtime's offline path, see generate())."""
    d = windows[0].shape[1]
    out = np.zeros((total, d), np.float64)
    wsum = np.zeros((total, 1))
    for w, s in zip(windows, starts):
        n = len(w)
        ramp = np.ones(n)
        k = min(overlap, n)
        if s > 0:
            ramp[:k] = (np.arange(k) + 1) / (k + 1)
        if s + n < total:
            ramp[n - k:] = np.minimum(ramp[n - k:], (k - np.arange(k)) / (k + 1))
        out[s:s + n] += w * ramp[:, None]
        wsum[s:s + n] += ramp[:, None]
    return (out / np.maximum(wsum, 1e-9)).astype(np.float32)


def baseline_plan(total: int, window: int, overlap: int) -> list[int]:
    """Window starts of the nearest-neighbour baseline's retrieval."""
    if total <= window:
        return [0]
    stride = window - overlap
    starts = list(range(0, total - window + 1, stride))
    if starts[-1] + window < total:
        starts.append(total - window)
    return starts


_ENGINES: dict = {}


def engine(model_path: str, threads: int = 2):
    """The C++ engine on an exported model file (cached per file and thread count)."""
    key = (str(model_path), threads)
    if key not in _ENGINES:
        from .native import load_native
        _ENGINES[key] = load_native("engine").Engine(str(model_path), threads)
    return _ENGINES[key]


def library_path(given: str | None) -> str:
    """--library as the CLI resolves it: the file given, else $MOTUS_LIBRARY, else the shipped one."""
    import os
    return given or os.environ.get("MOTUS_LIBRARY") or str(REPO / "assets" / "library" / "beat2.safetensors")


def own_takes(library: str, feats: np.ndarray, speaker: str) -> list[str]:
    """The library take that holds this very speech, with its mirror (found by content:
    Library.take_with_speech), so that retrieval never replays the reference's own capture."""
    from pathlib import Path as _P
    if not _P(library).is_file():
        return []
    from .native import load_native
    lib = load_native("library").Library.load(library)
    t = lib.take_with_speech(np.ascontiguousarray(feats, np.float32), speaker)
    return [] if t < 0 else [lib.takes[t]["group"] or lib.takes[t]["name"]]


def generate(model_path: str, audio16k: np.ndarray, steps=25, guidance=-1.0, sampler="ddim", seed=0,
             emotion=0, identity=0, uncond="", smooth_hz=-1.0, threads=2, retrieval: str | None = None,
             retrieval_strength: float | None = None, library: str | None = None,
             exclude: list[str] | None = None) -> np.ndarray:
    """Mono 16 kHz speech -> de-normalised motion (T, D): the runtime's one offline path
    (runtime/stream/render_offline.h through the binding), so the scores are of exactly what
    `motus render` publishes: its windows, pose-space cross-fades, root policy (pinned), silence
    gate and output low-pass (smooth_hz < 0: the model's, 0: off), and its retrieval-augmented
    sampling (None: the model's), with the library's `exclude` takes left out."""
    eng = engine(model_path, threads)
    # steps <= 0 / guidance < 0: the model's own (None, which the runtime's resolver fills in).
    return np.asarray(eng.render(np.ascontiguousarray(audio16k, np.float32), steps if steps and steps > 0 else None,
                                 float(guidance) if guidance is not None and guidance >= 0 else None, sampler,
                                 uncond or "", int(emotion), int(identity), int(seed), float(smooth_hz),
                                 retrieval=retrieval or "", retrieval_strength=retrieval_strength,
                                 library=library_path(library), exclude=list(exclude or [])))


def generate_live(motus_bin: str, model_path: str, audio16k: np.ndarray, args) -> tuple[np.ndarray, dict]:
    """Mono 16 kHz speech -> the motion `motus live` publishes when the speech is captured in real
    time (its windows, steps, guidance, playout and causal smoothing: the live defaults of the
    file unless --live-steps / --live-guidance / --live-window / --live-context say otherwise), read
    back from its BVH, and its --stats-json.
    Takes as long as the speech."""
    import subprocess
    import tempfile
    import soundfile as sf
    if not Path(motus_bin).exists():
        raise EvalError(f"{motus_bin}: no motus binary (build it: make, or pass --motus-bin)")
    with tempfile.TemporaryDirectory() as d:
        wav, bvh, st = Path(d) / "speech.wav", Path(d) / "live.bvh", Path(d) / "stats.json"
        sf.write(str(wav), np.asarray(audio16k, np.float32), 16000, subtype="FLOAT")
        cmd = [motus_bin, "live", "--audio", str(wav), "--realtime", "--out-bvh", str(bvh), "--stats-json", str(st),
               "--model", str(model_path), "--seed", str(args.seed), "--emotion", str(args.emotion_id),
               "--identity", str(args.identity_id)]  # live's own model threads (one), not --threads
        for flag, value in (("--steps", args.live_steps), ("--guidance", args.live_guidance),
                            ("--live-window", args.live_window), ("--context", args.live_context),
                            ("--smooth", getattr(args, "live_smooth", None)),
                            ("--retrieval", getattr(args, "retrieval", None)),
                            ("--retrieval-strength", getattr(args, "retrieval_strength", None)),
                            ("--library", getattr(args, "library", None))):
            if value is not None:
                cmd += [flag, str(value)]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            raise EvalError(f"motus live failed (rc {run.returncode}): {run.stderr.strip()[-300:]}")
        return read_reference(str(bvh), "bvh"), json.loads(st.read_text())


def live_run(args, audio16k: np.ndarray, feats: np.ndarray, speaker: str) -> tuple[np.ndarray | None, dict | None]:
    """With --live: (motion, stats) of `motus live` on this speech, already smoothed as live
    publishes it (so evaluate_clip must not filter it again); otherwise (None, None). `motus live`
    retrieves from the whole library: one that holds this speech's own take is refused."""
    if not args.live:
        return None, None
    if args.retrieval != "off":
        own = own_takes(library_path(args.library), feats, speaker)
        if own:
            raise EvalError(f"{library_path(args.library)}: holds this speech's own take ({own[0]}), which `motus live` "
                            "would retrieve: score it with `motus eval --live` (which leaves it out), --retrieval off, "
                            "or --library without it")
    rep, stats = generate_live(args.motus_bin, args.model, audio16k, args)
    return rep, {k: stats[k] for k in ("latency_ms", "deadline_misses", "windows", "smoothing") if k in stats}


def smooth(rep: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """The runtime's output low-pass (runtime/stream/pose_smoother.h, through the binding), for
    motion made elsewhere (--generated without the runtime's smoothing); cutoff 0 returns rep."""
    if not cutoff_hz:
        return rep
    from .native import load_native
    return np.asarray(load_native("motion_native").smooth_rep(np.asarray(rep, np.float32), float(cutoff_hz), 30.0))


def nearest_neighbour(feats: np.ndarray, paired: list, stats: dict, seg: int = 60, hop: int = 30) -> np.ndarray:
    """Motion retrieved by speech-feature distance from the training takes, cross-faded."""
    norm = lambda f: (f - stats["audio_mean"]) / stats["audio_std"]
    bank_a, bank_m = [], []
    for c in paired:
        fa = norm(c.audio)
        for s in range(0, len(fa) - seg + 1, 5):
            bank_a.append(fa[s:s + seg].reshape(-1))
            bank_m.append(c.rep[s:s + seg])
    bank_a = np.stack(bank_a).astype(np.float32)
    starts = baseline_plan(len(feats), seg, seg - hop)
    q = norm(feats)
    wins = []
    for s in starts:
        piece = q[s:s + seg]
        if len(piece) < seg:
            piece = np.concatenate([piece, np.repeat(piece[-1:], seg - len(piece), 0)])
        i = int(((bank_a - piece.reshape(-1)) ** 2).sum(1).argmin())
        wins.append(bank_m[i][: min(seg, len(feats) - s)])
    return baseline_crossfade(wins, starts, len(feats), overlap=seg - hop)


def random_clip(total: int, paired: list, rng: np.random.Generator, exclude: str = "") -> np.ndarray:
    pool = [c for c in paired if c.name != exclude] or paired
    c = pool[int(rng.integers(len(pool)))]
    reps = np.concatenate([c.rep] * (total // c.frames + 1))
    s = int(rng.integers(0, len(reps) - total + 1))
    return reps[s:s + total]


def score(rep: np.ndarray, ref_pos: np.ndarray, onsets: np.ndarray, ae) -> dict:
    pos = fgdmod.eval_positions(rep)
    z_gen, z_ref = fgdmod.latents(ae, pos), fgdmod.latents(ae, ref_pos)
    return {"fgd": M.frechet(z_gen, z_ref) if len(z_gen) > 1 and len(z_ref) > 1 else float("nan"),
            "beat_align": M.beat_align(M.motion_beats(pos), onsets),
            "diversity": M.diversity(z_gen), "l1_div": M.l1_diversity(pos), "speed_ratio": M.speed_ratio(pos, ref_pos),
            "hand_acc_p99": M.hand_acc_p99(pos),
            # GENEA-style human-likeness proxies, against the capture
            "acc_ratio": M.mean_acceleration(pos) / max(M.mean_acceleration(ref_pos), 1e-9),
            "jerk_ratio": M.mean_jerk(pos) / max(M.mean_jerk(ref_pos), 1e-9),
            "speed_hellinger": M.speed_hellinger(pos, ref_pos), "speed_follow": M.speed_follow(pos, ref_pos)}


def evaluate_clip(model, stats, feats, audio16k, ref_rep, paired, ae, args, exclude="", gen_rep=None) -> dict:
    # the speech's own take in the library (a renamed or cut reference included), before any gain
    own = [] if gen_rep is not None or args.retrieval == "off" else \
        own_takes(library_path(args.library), feats, model.cfg.identities[args.identity_id])
    if args.gain_db:   # the same speech through a louder or quieter microphone
        feats = apply_gain(feats, args.gain_db)
        audio16k = audio16k * np.float32(10.0 ** (args.gain_db / 20.0))
    if gen_rep is None:
        gen_rep = generate(args.model, audio16k, args.steps, args.guidance, args.sampler, args.seed,
                           args.emotion_id, args.identity_id, args.uncond, args.smooth, args.threads,
                           args.retrieval, args.retrieval_strength, args.library, own)
    else:
        gen_rep = smooth(gen_rep, args.smooth)
    n = min(len(feats), len(ref_rep), len(gen_rep))
    feats, ref_rep = feats[:n], ref_rep[:n]
    ref_pos = fgdmod.eval_positions(ref_rep)
    onsets = M.audio_onsets(audio16k)
    onsets = onsets[onsets < n / 30.0]
    rng = np.random.default_rng(args.seed)
    systems = {"model": gen_rep[:n],
               "mean_pose": np.repeat(stats["motion_mean"][None], n, 0),
               "random_clip": random_clip(n, paired, rng, exclude),
               "nearest_neighbour": nearest_neighbour(feats, [c for c in paired if c.name != exclude], stats)}
    out = {k: score(v, ref_pos, onsets, ae) for k, v in systems.items()}
    z_ref = fgdmod.latents(ae, ref_pos)
    out["reference"] = {"beat_align": M.beat_align(M.motion_beats(ref_pos), onsets),
                        "diversity": M.diversity(z_ref), "l1_div": M.l1_diversity(ref_pos),
                        "hand_acc_p99": M.hand_acc_p99(ref_pos), "mean_acceleration": M.mean_acceleration(ref_pos),
                        "mean_jerk": M.mean_jerk(ref_pos), "frames": n}
    return out


def load_corpus(path, src=DEFAULT_SRC):
    """The corpus cache at path; when there is none, the paired takes of src are read into it
    (a few seconds: the baselines need only paired speech, not the motion prior)."""
    from . import corpus
    if not (Path(path) / "corpus.pkl").exists() and not Path(path).is_file():
        if not Path(src).exists():
            raise EvalError(f"{path}: no corpus cache, and no data at {src} to build one "
                            f"(python -m motus_train.corpus_build --out {path})")
        from .corpus_build import build
        print(f"eval: no corpus cache at {path}; reading the paired takes of {src} into it", file=sys.stderr)
        try:
            build([Path(src)], Path(path), log=lambda *_: None, paired_only=True)
        except (OSError, ValueError) as e:
            raise EvalError(f"{src}: {e}") from e
    try:
        return corpus.load(str(path))
    except FileNotFoundError as e:
        raise EvalError(str(e)) from e


def train_fgd(corpus_path, out, steps):
    c = load_corpus(corpus_path)
    wins = [fgdmod.windows(fgdmod.eval_positions(clip.rep), stride=30) for clip in c.train]
    wins = np.concatenate([w for w in wins if len(w)])
    ae = fgdmod.train_autoencoder(wins.astype(np.float32), steps=steps)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fgdmod.save(ae, out)
    print(f"wrote {out}: trained on {len(wins)} windows of {fgdmod.WINDOW} frames")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model")
    ap.add_argument("--audio")
    ap.add_argument("--reference")
    ap.add_argument("--reference-format", choices=FORMATS)
    ap.add_argument("--generated", help="(T, D) float32 .npy motion representation to score as `model` "
                                        "(`motus eval` passes the runtime's output and --smooth 0)")
    ap.add_argument("--generated-smooth", type=float, default=None,
                    help="the low-pass the --generated motion already had, Hz (recorded in the settings)")
    ap.add_argument("--generated-live", metavar="STATS_JSON",
                    help="the --generated motion is what the live pipeline published; STATS_JSON is its `--stats-json` "
                         "(`motus eval --live` passes them): recorded under \"live\"")
    ap.add_argument("--heldout", action="store_true", help="every held-out paired take of the corpus")
    ap.add_argument("--live", action="store_true",
                    help="score what `motus live --realtime` publishes (real time: as long as the speech) instead "
                         "of the offline render; its latency and deadline misses go into the JSON")
    ap.add_argument("--live-steps", type=int, default=None, help="with --live: sampler steps (default: the model's live steps)")
    ap.add_argument("--live-guidance", type=float, default=None, help="with --live: guidance (default: the model's live guidance)")
    ap.add_argument("--live-window", type=int, default=None, help="with --live: frames per live window (default: live's)")
    ap.add_argument("--live-context", type=int, default=None, help="with --live: frames clamped to the previous output (default: live's)")
    ap.add_argument("--motus-bin", default=native.motus_bin(),
                    help="with --live: the motus executable (default $MOTUS_BUILD/bin/motus, else build/bin/motus)")
    ap.add_argument("--val-tail", type=float, default=0.0, metavar="FRAC",
                    help="with --heldout: the last FRAC of every paired take is the held-out speech (as "
                         "`train --val-tail`); the baselines draw on the rest")
    ap.add_argument("--json")
    ap.add_argument("--corpus", default=str(DEFAULT_CORPUS),
                    help="corpus cache for the baselines (built from --data-src's paired takes when missing)")
    ap.add_argument("--data-src", default=str(DEFAULT_SRC))
    ap.add_argument("--fgd", default=str(DEFAULT_FGD))
    ap.add_argument("--train-fgd", action="store_true")
    ap.add_argument("--fgd-steps", type=int, default=1500)
    ap.add_argument("--out")
    ap.add_argument("--steps", type=int, default=None,
                    help="offline sampler steps (default: the model's, as `motus render` uses them)")
    ap.add_argument("--guidance", type=float, default=None)
    ap.add_argument("--uncond", choices=["style", "speech"], default=None, help="guidance ∅ pass (default: the model's)")
    ap.add_argument("--sampler", choices=["ddim", "ddpm"], default="ddim")
    ap.add_argument("--smooth", type=float, default=None,
                    help="output low-pass cutoff applied to the model's motion, Hz (default: the model's; 0 = off)")
    ap.add_argument("--retrieval", choices=["off", "inpaint", "guide", "init"], default=None,
                    help="retrieval-augmented sampling (docs/retrieval.md; default: the model's)")
    ap.add_argument("--retrieval-strength", type=float, default=None, help="0..1 (default: the model's)")
    ap.add_argument("--library", default=None,
                    help="motion library for retrieval (default $MOTUS_LIBRARY, else the shipped one); it must not "
                         "hold the scored take: motus_train.cv builds one per fold without its held-out takes")
    ap.add_argument("--gain-db", type=float, default=0.0,
                    help="play the speech this many dB louder (negative: quieter) to measure how the "
                         "motion depends on the microphone level; |gain| <= 30")
    ap.add_argument("--emotion", default="neutral")
    ap.add_argument("--identity", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    return ap


def prepare(args):
    """(model, statistics, FGD autoencoder) for args.model, with args' sampler settings resolved
    to the file's defaults where not given (as `motus render` resolves them)."""
    from .export import load
    try:
        model, stats, _ = load(args.model)
    except (OSError, ValueError, KeyError) as e:
        raise EvalError(f"{args.model}: cannot load model: {e}") from e
    if not Path(args.fgd).exists():
        raise EvalError(f"{args.fgd}: no FGD autoencoder; train it with --train-fgd")
    ae = fgdmod.load(args.fgd)
    cfg = model.cfg
    args.guidance = cfg.guidance if args.guidance is None else args.guidance
    args.uncond = args.uncond or cfg.uncond
    smooth_given = args.smooth
    args.smooth = cfg.smooth_hz if args.smooth is None else args.smooth
    if not 0.0 <= args.smooth < 15.0:
        raise EvalError(f"--smooth {args.smooth}: outside [0, 15) Hz")
    if args.generated_live and not args.generated:
        raise EvalError("--generated-live describes a --generated motion: give both")
    if args.live:
        if args.generated or args.gain_db:
            raise EvalError("--live generates its own motion from the speech as recorded: "
                            "not with --generated or --gain-db")
        # live publishes it smoothed already: an explicit --smooth goes to motus live instead
        args.live_smooth = None if smooth_given is None else args.smooth
        args.smooth = 0.0
    if not abs(args.gain_db) <= 30.0:
        raise EvalError(f"--gain-db {args.gain_db}: outside [-30, 30] dB")
    if args.emotion not in cfg.emotions:
        raise EvalError(f"--emotion {args.emotion}: not one of {cfg.emotions}")
    args.emotion_id = cfg.emotions.index(args.emotion)
    if args.steps is None:
        args.steps = cfg.offline_steps
    elif not 1 <= args.steps <= cfg.diffusion_steps:
        raise EvalError(f"--steps {args.steps}: outside 1..{cfg.diffusion_steps}")
    return model, stats, ae


def paired_train(corpus, where) -> list:
    paired = [c for c in corpus.train if c.audio is not None]
    if not paired:
        raise EvalError(f"{where}: no paired training takes for the baselines")
    return paired


def score_heldout(args, model, stats, ae, corpus, seconds: float = 0.0) -> dict:
    """Every held-out paired take of corpus (mirrors skipped), scored with evaluate_clip against
    the baselines drawn from corpus's paired training takes, and their mean. seconds > 0: only
    the first seconds of each take (short runs)."""
    import dataclasses
    from .native import load_native
    feat = load_native("features")
    cfg = model.cfg
    paired = paired_train(corpus, args.corpus)
    results = {}
    for c in [c for c in corpus.val if c.audio is not None and "_mirror" not in c.name]:
        wav = {"beat2": "paired/beat2", "zeggs": "paired/zeggs"}[c.source]
        take = c.meta.get("take", c.name)
        audio = np.asarray(feat.load_audio(str(Path(args.data_src) / wav / (take + ".wav"))))
        if "tail_start" in c.meta:   # the held-out end of the take: its speech from there on
            audio = audio[int(round(c.meta["tail_start"] * 16000 / 30.0)):]
        if seconds > 0:
            n = int(round(seconds * 30))
            c = dataclasses.replace(c, rep=c.rep[:n], audio=c.audio[:n])
            audio = audio[: int(round(seconds * 16000))]
        args.identity_id = c.identity if args.identity is None else cfg.identities.index(args.identity)
        gen, live = live_run(args, audio, c.audio, cfg.identities[args.identity_id])
        results[c.name] = evaluate_clip(model, stats, c.audio, audio, c.rep, paired, ae, args, c.name, gen)
        if live is not None:
            results[c.name]["live"] = live
    keys = [k for k in results]
    results["mean"] = {s: {m: float(np.mean([results[k][s][m] for k in keys]))
                           for m in results[keys[0]][s]} for s in SYSTEMS}
    return results


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    try:
        if args.train_fgd:
            train_fgd(args.corpus, args.out or str(DEFAULT_FGD), args.fgd_steps)
            return 0
        if not args.model or not args.json:
            ap.error("--model and --json are required")
        model, stats, ae = prepare(args)
        cfg = model.cfg
        corpus = load_corpus(args.corpus, args.data_src)
        if args.val_tail:
            from .corpus import split_tails
            corpus = split_tails(corpus, args.val_tail)
        paired = paired_train(corpus, args.corpus)
        from .native import load_native
        feat = load_native("features")
        results = {}
        if args.heldout:
            results = score_heldout(args, model, stats, ae, corpus)
        else:
            if not (args.audio and args.reference and args.reference_format):
                ap.error("--audio, --reference and --reference-format are required (or --heldout)")
            if not Path(args.audio).exists():
                raise EvalError(f"{args.audio}: no such file")
            audio = np.asarray(feat.load_audio(args.audio))
            feats = np.asarray(feat.extract(audio), np.float32)
            ref = read_reference(args.reference, args.reference_format)
            args.identity_id = cfg.identities.index(args.identity) if args.identity else 0
            gen, live = live_run(args, audio, feats, cfg.identities[args.identity_id])
            if args.generated:
                gen = np.load(args.generated).astype(np.float32)
                if gen.ndim != 2 or gen.shape[1] != cfg.rep_dim:
                    raise EvalError(f"{args.generated}: expected (T, {cfg.rep_dim}), got {gen.shape}")
            results = evaluate_clip(model, stats, feats, audio, ref, paired, ae, args,
                                    Path(args.reference).stem, gen)
            if live is not None:
                results["live"] = live
            if args.generated_live:
                try:
                    results["live"] = json.loads(Path(args.generated_live).read_text())
                except (OSError, ValueError) as e:
                    raise EvalError(f"{args.generated_live}: not a live stats JSON ({e})")
        smoothed = args.generated_smooth if args.generated and args.generated_smooth is not None else args.smooth
        results["settings"] = {"steps": args.steps, "guidance": args.guidance, "uncond": args.uncond, "sampler": args.sampler,
                               "smooth_hz": smoothed, "path": "runtime offline pipeline (render_offline)", "gain_db": args.gain_db, "seed": args.seed, "generated_by": "engine" if args.generated else "engine (motus_engine.Engine.render)",
                               "retrieval": args.retrieval, "retrieval_strength": args.retrieval_strength,
                               "library": library_path(args.library) if args.retrieval not in (None, "off") else None}
        if args.generated_live:
            results["settings"].update({"path": "runtime live pipeline (runtime/stream/pipeline_live.h), the speech at "
                                                "wall-clock speed", "generated_by": "engine (live)",
                                        "smoothing": "live's own (run ahead over its lookahead, not offline's lag-free filter)"})
        if args.live:
            results["settings"].update({
                "path": "motus live --realtime (runtime/stream/pipeline_live.h)", "generated_by": "motus live",
                "steps": args.live_steps if args.live_steps is not None else cfg.live_steps,
                "live_window": args.live_window, "live_context": args.live_context,
                "guidance": args.live_guidance if args.live_guidance is not None else
                (cfg.live_guidance if cfg.live_guidance >= 0 else cfg.guidance),
                "smooth_hz": (cfg.live_smooth_hz if cfg.live_smooth_hz >= 0 else cfg.smooth_hz)
                if args.live_smooth is None else args.live_smooth,
                "smoothing": "live's own (run ahead over its lookahead, not offline's lag-free filter)"})
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(finite_json(results), indent=1, allow_nan=False))
        table = results.get("mean", results)
        width = {m: max(14, len(m) + 2) for m in COLUMNS}
        print(f"{'system':<18}" + "".join(f"{m:>{width[m]}}" for m in COLUMNS))
        for s in SYSTEMS:
            print(f"{s:<18}" + "".join(f"{table[s][m]:>{width[m]}.4f}" for m in COLUMNS))
        return 0
    except EvalError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
