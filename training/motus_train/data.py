"""Training shards from the real capture: `python -m motus_train.data build --src ../shared/data --out data/`.

Every clip is imported onto the canonical skeleton, resampled to 30 fps, encoded (representation
v1) and written to data/shards/<split>-<source>.npz (rep (N,316) float32, offsets (C+1,) int64:
clip c is rep[offsets[c]:offsets[c+1]]). data/manifest.json lists each clip (source, file,
licence, parts, minutes, labels, wav path, split, shard, index); data/stats.npz holds the
normalisation mean/std over the train split (parts masked). The split is by file (mirrored
ZEGGS copies follow their original)."""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tarfile
from pathlib import Path

import numpy as np

from . import importers, representation as rep, skeleton as sk

FPS = 30.0
EMOTIONS = ["neutral", "happiness", "anger", "sadness", "contempt", "surprise", "fear", "disgust"]  # BEAT order
BANDAI_EMOTION = {"normal": "neutral", "happy": "happiness", "angry": "anger", "sad": "sadness"}
LICENCE = {"beat2": "CC BY-NC 4.0", "zeggs": "CC BY-NC-ND 4.0", "bandai": "CC BY-NC 4.0",
           "cmu": "CMU Graphics Lab: free for research and commercial use, no resale"}


def _split(key: str, validation_every: int = 10) -> str:
    h = int(hashlib.sha1(key.encode()).hexdigest()[:8], 16)
    return "validation" if h % validation_every == 0 else "train"


def _unpack_bandai(src: Path, out: Path) -> Path:
    dest = out / "bandai-namco"
    marker = dest / ".unpacked"
    if not marker.exists():
        with tarfile.open(src / "motion" / "bandai-namco.tar.xz", "r|xz") as tf:
            for m in tf:
                if m.isfile() and (m.name.endswith(".bvh") or m.name.endswith(".json") or "LICENSE" in m.name.upper()):
                    tf.extract(m, out, filter="data")
        marker.write_text("ok\n")
    return dest


def collect(src: Path, out: Path):
    """(source, path, wav or None, labels) for every take under src, found by layouts.discover in
    any published layout (BEAT2, BEAT, ZEGGS, Bandai, CMU); ../shared/data's Bandai archive is
    unpacked into out first."""
    from . import layouts
    takes = []
    if (src / "motion" / "bandai-namco.tar.xz").exists():
        takes += layouts.discover(_unpack_bandai(src, out))
    out_abs = out.resolve()
    takes += [t for t in layouts.discover(src) if out_abs not in t.path.resolve().parents]
    items = []
    for t in takes:
        if t.source == "bandai":
            m = layouts.BANDAI_NAME.match(t.name)
            lab = {"speaker": f"bandai:dataset-{m.group(1)}", "style": t.style}
        else:
            who = t.identity.split("_", 1)[-1] if "_" in t.identity else t.identity
            lab = {"speaker": f"{t.identity.split('_', 1)[0]}:{who}"}
            if t.source == "zeggs":
                lab["style"] = t.style
        emotion = BANDAI_EMOTION.get(t.style) or ("neutral" if t.source == "zeggs" else None)
        if emotion:
            lab["emotion"] = emotion
        items.append((t.source, t.path, t.wav, lab))
    return items


def load(source: str, path: Path) -> rep.Clip:
    if path.suffix == ".npz":
        return importers.read_smplx_npz(path)
    if path.suffix == ".npy":
        return importers.read_zeggs9_npy(path)
    return importers.read_bvh(path)


def build(src: Path, out: Path, limit: int | None = None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    (out / "shards").mkdir(exist_ok=True)
    items = collect(src, out)
    if limit:
        items = items[:limit]
    speakers = sorted({lab["speaker"] for _, _, _, lab in items})
    buckets: dict[str, list] = {}
    clips, errors = [], []
    for source, path, wav, lab in items:
        try:
            c = importers.resample(load(source, path), FPS)
        except Exception as e:  # one bad file must not stop the build; it is reported
            errors.append(f"{path}: {e}")
            continue
        r = rep.encode(c).astype(np.float32)
        split = _split(path.name.replace("_mirror", ""))
        shard = f"{split}-{source}"
        buckets.setdefault(shard, []).append(r)
        clips.append({
            "source": source, "file": str(path), "licence": LICENCE[source], "wav": str(wav) if wav else None,
            "fps": FPS, "frames": int(r.shape[0]), "minutes": r.shape[0] / FPS / 60.0,
            "parts": [p for p, on in zip(sk.PARTS, c.parts) if on], "speaker": lab["speaker"],
            "identity": speakers.index(lab["speaker"]), "emotion": lab.get("emotion"),
            "emotion_id": EMOTIONS.index(lab["emotion"]) if lab.get("emotion") else -1,
            "style": lab.get("style"), "split": split, "shard": shard, "index": len(buckets[shard]) - 1,
        })
        print(f"{source:7s} {split:10s} {r.shape[0]:6d} frames  {path.name}", file=sys.stderr)
    for shard, reps in buckets.items():
        offsets = np.cumsum([0] + [x.shape[0] for x in reps]).astype(np.int64)
        np.savez(out / "shards" / f"{shard}.npz", rep=np.concatenate(reps), offsets=offsets)
    train = [(buckets[c["shard"]][c["index"]], np.array([p in c["parts"] for p in sk.PARTS])) for c in clips
             if c["split"] == "train"]
    stats = rep.compute_stats([t[0] for t in train], [t[1] for t in train])
    np.savez(out / "stats.npz", mean=stats.mean, std=stats.std)
    summary = {}
    for c in clips:
        s = summary.setdefault(c["source"], {"minutes": 0.0, "clips": 0, "parts": c["parts"]})
        s["minutes"] += c["minutes"]
        s["clips"] += 1
    manifest = {"rep_version": rep.REP_VERSION, "rep_dim": rep.REP_DIM, "fps": FPS,
                "skeleton_version": sk.canonical().version, "parts": list(sk.PARTS),
                "part_columns": rep.PART_COLUMNS, "emotions": EMOTIONS, "identities": speakers,
                "summary": summary, "errors": errors, "clips": clips}
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return manifest


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m motus_train.data")
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="build training shards")
    b.add_argument("--src", default="../shared/data", type=Path)
    b.add_argument("--out", default="data", type=Path)
    b.add_argument("--limit", type=int, default=None, help="only the first N files (smoke tests)")
    c = sub.add_parser("convert", help="any supported motion file -> canonical BVH")
    c.add_argument("input", type=Path)
    c.add_argument("output", type=Path)
    a = ap.parse_args(argv)
    if a.cmd == "convert":
        from .bvh import write_bvh
        try:
            clip = load("", a.input)
        except (ValueError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        write_bvh(clip, a.output)
        print(f"{a.input}: {clip.frames} frames at {clip.fps:g} fps -> {a.output}")
        return 0
    m = build(a.src, a.out, a.limit)
    for src, s in m["summary"].items():
        print(f"{src:7s} {s['clips']:5d} clips {s['minutes']:8.1f} min  parts: {','.join(s['parts'])}")
    for e in m["errors"]:
        print("error:", e)
    return 1 if m["errors"] and not m["clips"] else 0


if __name__ == "__main__":
    sys.exit(main())
