"""Build the training corpus cache from ../shared/data with MOTION's readers and AUDIO's features.

  python -m motus_train.corpus_build --src ../shared/data --out training/runs/cache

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


def make(name, source, clip: R.Clip, identity: str, emotion: int, audio=None) -> Clip:
    clip = resample(clip)
    rep = R.encode(clip).astype(np.float32)
    if audio is not None:
        n = min(len(rep), len(audio))
        rep, audio = rep[:n], audio[:n].astype(np.float32)
    return Clip(name, source, rep, np.asarray(clip.parts, bool), DEFAULT_IDENTITIES.index(identity), emotion,
                audio, {"licence": LICENCES[source]})


def features(wav: Path):
    from .native import load_native
    f = load_native("features")
    return np.asarray(f.extract(f.load_audio(str(wav))), np.float32), str(f.VERSION)


def bandai_clips(archive: Path, unpack: Path, log):
    from .bvh import read_bvh
    if not any(unpack.rglob("*.bvh")):
        log(f"unpacking {archive} -> {unpack}")
        unpack.mkdir(parents=True, exist_ok=True)
        with tarfile.open(archive) as tf:
            tf.extractall(unpack, filter="data")
    files = sorted(unpack.rglob("*.bvh"))
    for i, p in enumerate(files):
        m = re.match(r"dataset-\d+_(.+)_([a-z-]+)_\d+$", p.stem)
        style = m.group(2) if m else "normal"
        try:
            clip = read_bvh(p)
        except Exception as e:  # one bad file must not stop the build; say which
            log(f"skip {p.name}: {e}")
            continue
        yield i, make(p.stem, "bandai", clip, "bandai", emotion_of(style))


def paired_and_other(src: Path, log):
    from .bvh import read_bvh
    out, fv = [], "unknown"
    for p in sorted((src / "motion" / "cmu").glob("*.bvh")):
        out.append(make(p.stem, "cmu", read_bvh(p), "cmu_131", emotion_of("normal")))
    z = src / "paired" / "zeggs"
    for p in sorted(z.glob("*.bvh")):
        wav = p.with_suffix(".wav")
        audio, fv = features(wav) if wav.exists() else (None, fv)
        out.append(make(p.stem, "zeggs", read_bvh(p), "zeggs_actress", emotion_of("normal"), audio))
    try:
        from . import importers  # MOTION: BEAT2 npz and ZEGGS 9-joint npy
    except ImportError:
        importers = None
        log("motus_train.importers not available: BEAT2 npz and ZEGGS npy skipped")
    if importers is not None:
        for p in sorted(z.glob("*.npy")) + sorted((src / "paired" / "beat2").glob("*.npz")) + \
                sorted((src / "motion" / "beat2").glob("*.npz")):
            try:
                clip = importers.read_zeggs9_npy(p) if p.suffix == ".npy" else importers.read_smplx_npz(p)
            except Exception as e:  # one bad file must not stop the build; say which
                log(f"skip {p}: {e}")
                continue
            wav = p.with_suffix(".wav")
            audio = None
            if wav.exists():
                audio, fv = features(wav)
            src_name = "zeggs" if p.suffix == ".npy" else "beat2"
            ident = "zeggs_actress" if src_name == "zeggs" else "beat2_scott"
            out.append(make(p.stem, src_name, clip, ident, emotion_of("normal"), audio))
    return out, fv


def build(src: Path, out: Path, log=print, bandai_limit: int = 0) -> Corpus:
    t0 = time.time()
    from .export import skeleton_version
    train, val = [], []
    arch = src / "motion" / "bandai-namco.tar.xz"
    unpack = out / "bandai"
    if arch.exists():
        for i, c in bandai_clips(arch, unpack, log):
            if bandai_limit and i >= bandai_limit:
                break
            (val if i % 20 == 10 else train).append(c)
    others, fv = paired_and_other(src, log)
    for c in others:
        (val if c.name in VAL_FILES else train).append(c)
    corpus = Corpus(train, val, features_version=fv, skeleton_version=skeleton_version())
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "corpus.pkl", "wb") as f:
        pickle.dump(corpus, f, protocol=pickle.HIGHEST_PROTOCOL)
    (out / "summary.json").write_text(json.dumps(corpus.summary(), indent=1))
    log(f"built {len(train)} train / {len(val)} val clips in {time.time() - t0:.0f} s: {json.dumps(corpus.summary())}")
    return corpus


def from_shards(shards: Path, out: Path, log=print) -> Corpus:
    """The corpus from MOTION's data build (`python -m motus_train.data build`, training/DATA.md):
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
    ap.add_argument("--src", default="../shared/data")
    ap.add_argument("--out", default="training/runs/cache")
    ap.add_argument("--bandai-limit", type=int, default=0, help="first N Bandai files only (smoke runs)")
    ap.add_argument("--shards", help="read MOTION's data build (manifest.json + shards/) instead of the raw files")
    args = ap.parse_args(argv)
    if args.shards:
        from_shards(Path(args.shards), Path(args.out))
        return 0
    src = Path(args.src)
    if not (src / "README.md").exists() and not (src / "paired").exists():
        print(f"error: {src}: not the shared data folder (no paired/ inside)", file=sys.stderr)
        return 1
    build(src, Path(args.out), bandai_limit=args.bandai_limit)
    return 0


if __name__ == "__main__":
    sys.exit(main())
