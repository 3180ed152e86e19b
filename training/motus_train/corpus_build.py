"""Build the training corpus cache with the motion readers and the speech features.

  python -m motus_train.corpus_build --src ../shared/data --out training/runs/cache
  python -m motus_train.corpus_build --src /data/beat_v2.0.0 --src /data/ZeroEGGS/data/original --out cache

--src takes ../shared/data or any release in its published layout (BEAT2, BEAT, ZEGGS, Bandai,
CMU: motus_train.layouts), once or several times.

Motion: every source retargeted to the canonical skeleton (motus_train.bvh / importers), resampled
to 30 fps, encoded (motus_train.representation). Speech: runtime features through the
motus_features binding (the same code the C++ runtime runs). Validation is held out by file:
the paired takes listed in VAL_FILES and every 20th motion-only file.
"""
from __future__ import annotations

import argparse
import json
import pickle
import re
import sys
import tarfile
import time
from pathlib import Path

import numpy as np

from . import layouts
from . import representation as R
from .config import DEFAULT_EMOTIONS, DEFAULT_IDENTITIES
from .corpus import STYLE_EMOTION, Corpus
from .windows import Clip

FPS = 30
VAL_FILES = {"2_scott_0_2_2", "067_Speech_2_x_1_0"}   # one held-out take per paired speaker
LICENCES = {"beat2": "CC BY-NC 4.0", "zeggs": "CC BY-NC-ND 4.0", "bandai": "CC BY-NC 4.0", "cmu": "CMU (free, no resale)"}


def resample(clip: R.Clip, fps: int = FPS) -> R.Clip:
    """Integer-ratio decimation (120 -> 30, 60 -> 30) or nearest-frame for other rates."""
    if abs(clip.fps - fps) < 1e-6:
        return clip
    idx = np.round(np.arange(0, clip.frames - 1e-9, clip.fps / fps)).astype(int)
    idx = idx[idx < clip.frames]
    return R.Clip(fps, clip.root[idx], clip.quats[idx], clip.parts, dict(clip.meta))


def emotion_of(style: str) -> int:
    return DEFAULT_EMOTIONS.index(STYLE_EMOTION.get(style, "neutral"))


def make(name, source, clip: R.Clip, identity: int, emotion: int, audio=None) -> Clip:
    clip = resample(clip)
    rep = R.encode(clip).astype(np.float32)
    if audio is not None:
        n = min(len(rep), len(audio))
        rep, audio = rep[:n], audio[:n].astype(np.float32)
    return Clip(name, source, rep, np.asarray(clip.parts, bool), identity, emotion,
                audio, {"licence": LICENCES.get(source, "see the release")})


def features(wav: Path):
    from .native import load_native
    f = load_native("features")
    return np.asarray(f.extract(f.load_audio(str(wav))), np.float32), str(f.VERSION)


def unpack_archive(archive: Path, unpack: Path, log) -> Path:
    if not any(unpack.rglob("*.bvh")):
        log(f"unpacking {archive} -> {unpack}")
        unpack.mkdir(parents=True, exist_ok=True)
        with tarfile.open(archive) as tf:
            tf.extractall(unpack, filter="data")
    return unpack


def read_motion(take: layouts.Take) -> R.Clip:
    if take.reader == "smplx":
        from .importers import read_smplx_npz
        return read_smplx_npz(take.path)
    if take.reader == "zeggs9":
        from .importers import read_zeggs9_npy
        return read_zeggs9_npy(take.path)
    from .bvh import read_bvh
    return read_bvh(take.path)


def assign_splits(takes: list[layouts.Take], val_files=VAL_FILES, bandai_every: int = 20) -> list[str]:
    """The release's own split where it has one (BEAT2's CSV); else the takes named in val_files
    (with their mirrors) and every bandai_every-th Bandai file are held out; the rest train."""
    bandai = sorted((t for t in takes if t.source == "bandai"), key=lambda t: t.name)
    held = {id(t) for i, t in enumerate(bandai) if i % bandai_every == bandai_every // 2}
    return [t.split or ("val" if t.group in val_files or t.name in val_files or id(t) in held else "train")
            for t in takes]


def build(src, out: Path, log=print, bandai_limit: int = 0, val_files=VAL_FILES, paired_only: bool = False) -> Corpus:
    """Every take layouts.discover finds under src (any published layout; the Bandai archive of
    ../shared/data is unpacked into out first), read onto the canonical skeleton at 30 fps, with
    speech features where a take has a wav. paired_only: only the takes with speech (seconds, for
    the evaluation baselines; no motion prior)."""
    t0 = time.time()
    from .export import skeleton_version
    out = Path(out)
    takes = []
    out_abs = out.resolve()
    for root in [Path(p) for p in (src if isinstance(src, (list, tuple)) else [src])]:
        arch = root / "motion" / "bandai-namco.tar.xz"
        if arch.exists() and not paired_only:
            takes += layouts.discover(unpack_archive(arch, out / "bandai", log))
        takes += [t for t in layouts.discover(root) if out_abs not in t.path.resolve().parents
                  and (t.wav is not None or not paired_only)]
    if bandai_limit:
        keep = {id(t) for t in sorted((t for t in takes if t.source == "bandai"), key=lambda t: t.name)[:bandai_limit]}
        takes = [t for t in takes if t.source != "bandai" or id(t) in keep]
    identities = list(DEFAULT_IDENTITIES)
    train, val, fv = [], [], "unknown"
    for take, split in zip(takes, assign_splits(takes, val_files)):
        try:
            clip = read_motion(take)
        except Exception as e:  # one bad file must not stop the build; say which
            log(f"skip {take.path}: {e}")
            continue
        audio = None
        if take.wav is not None:
            audio, fv = features(take.wav)
        if take.identity not in identities:
            identities.append(take.identity)
        c = make(take.name, take.source, clip, identities.index(take.identity), emotion_of(take.style), audio)
        (val if split == "val" else train).append(c)
    corpus = Corpus(train, val, identities=identities, features_version=fv, skeleton_version=skeleton_version())
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "corpus.pkl", "wb") as f:
        pickle.dump(corpus, f, protocol=pickle.HIGHEST_PROTOCOL)
    (out / "summary.json").write_text(json.dumps(corpus.summary(), indent=1))
    log(f"built {len(train)} train / {len(val)} val clips in {time.time() - t0:.0f} s: {json.dumps(corpus.summary())}")
    return corpus


def from_shards(shards: Path, out: Path, log=print) -> Corpus:
    """The corpus from the motion data build (`python -m motus_train.data build`, training/DATA.md):
    its retargeted 30 fps representation, relabelled with this package's identity/emotion tables
    and split (VAL_FILES and every 20th Bandai file held out); speech features for the paired clips."""
    t0 = time.time()
    from .export import skeleton_version
    man = json.loads((shards / "manifest.json").read_text())
    if man.get("rep_dim") != R.REP_DIM:
        raise ValueError(f"{shards}: rep_dim {man.get('rep_dim')} != {R.REP_DIM}")
    arrays: dict = {}
    ident = {"beat2": "beat2_scott", "zeggs": "zeggs_actress", "bandai": "bandai", "cmu": "cmu_131"}
    bandai = sorted((c for c in man["clips"] if c["source"] == "bandai"), key=lambda c: Path(c["file"]).stem)
    held_bandai = {id(c) for i, c in enumerate(bandai) if i % 20 == 10}
    train, val, fv = [], [], "unknown"
    for c in man["clips"]:
        if c["shard"] not in arrays:
            z = np.load(shards / "shards" / f"{c['shard']}.npz")
            arrays[c["shard"]] = (z["rep"], z["offsets"])
        rep_all, off = arrays[c["shard"]]
        rep = np.asarray(rep_all[off[c["index"]]:off[c["index"] + 1]], np.float32)
        parts = np.array([p in c["parts"] for p in man["parts"]], bool)
        name = Path(c["file"]).stem
        audio = None
        if c.get("wav"):
            audio, fv = features(Path(c["wav"]))
            n = min(len(rep), len(audio))
            rep, audio = rep[:n], audio[:n]
        clip = Clip(name, c["source"], rep, parts, DEFAULT_IDENTITIES.index(ident[c["source"]]),
                    emotion_of(c.get("style") or "normal"), audio, {"licence": LICENCES[c["source"]]})
        (val if name in VAL_FILES or id(c) in held_bandai else train).append(clip)
    corpus = Corpus(train, val, features_version=fv, skeleton_version=skeleton_version())
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "corpus.pkl", "wb") as f:
        pickle.dump(corpus, f, protocol=pickle.HIGHEST_PROTOCOL)
    (out / "summary.json").write_text(json.dumps(corpus.summary(), indent=1))
    log(f"built {len(train)} train / {len(val)} val clips from {shards} in {time.time() - t0:.0f} s: "
        f"{json.dumps(corpus.summary())}")
    return corpus


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--src", action="append", help="data root (repeatable; default ../shared/data)")
    ap.add_argument("--out", default="training/runs/cache")
    ap.add_argument("--bandai-limit", type=int, default=0, help="first N Bandai files only (smoke runs)")
    ap.add_argument("--shards", help="read the motion data build (manifest.json + shards/) instead of the raw files")
    args = ap.parse_args(argv)
    if args.shards:
        from_shards(Path(args.shards), Path(args.out))
        return 0
    src = [Path(p) for p in (args.src or ["../shared/data"])]
    try:
        build(src, Path(args.out), bandai_limit=args.bandai_limit)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
