"""Finds the takes of a motion/speech release in its published folder layout.

  python -m motus_train.layouts ROOT        # lists what a corpus build would read, by source

Recognised, anywhere under ROOT (so a download can be pointed at whole, or one folder of it):
- BEAT2 (`beat_v2.0.0/beat_<language>_v2.0.0/`): `smplxflame_30/<id>.npz` SMPL-X motion,
  speech in the sibling `wave16k/<id>.wav`, the split in the sibling `train_test_split.csv`
  (columns `id,type`; `train` and `additional` train, `val` and `test` are held out).
- BEAT v1 (`beat_<language>_v0.2.1/<speaker>/`): `<id>.bvh` with `<id>.wav` beside it.
- ZEGGS (`data/original/` or `data/clean/`): `NNN_<Style>_<take>_[mirror_]x_<a>_<b>.bvh` with the
  `.wav` beside it, and the 9-joint `.npy` exports under the same names. A mirrored take follows its
  original into the same split.
- Bandai-Namco (`dataset-N_<content>_<style>_NNN.bvh`), CMU (`<subject>_<take>.bvh`), and any
  other BVH or AMASS-style `.npz`, with speech when a `.wav` of the same name sits beside it.
BEAT/BEAT2 take names are `<speaker id>_<speaker name>_<...>`; each speaker is an identity.
Styles that are emotions set the emotion id (ZEGGS Happy/Angry/Sad/Tired; Bandai as corpus.py);
the rest, and every BEAT take (its emotion annotations are not read yet), count as neutral.
"""
from __future__ import annotations

import csv
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

BEAT_NAME = re.compile(r"^(\d+)_([a-z]+)_\d+_\d+_\d+$")
ZEGGS_NAME = re.compile(r"^(\d{3})_([A-Za-z]+)_(\d+)_(mirror_)?x_(\d+)_(\d+)$")
BANDAI_NAME = re.compile(r"^dataset-(\d+)_(.+)_([a-z-]+)_(\d+)$")
CMU_NAME = re.compile(r"^(\d+)_(\d+)$")
ZEGGS_EMOTION = {"neutral": "neutral", "happy": "happy", "angry": "angry", "sad": "sad", "tired": "tired"}


@dataclass
class Take:
    path: Path                 # motion file
    reader: str                # "bvh" | "smplx" | "zeggs9"
    source: str                # "beat2" | "beat" | "zeggs" | "bandai" | "cmu" | "bvh" | "npz"
    identity: str              # speaker / performer name, one style-matrix identity each
    style: str = "normal"      # the release's style label (emotion lookup in corpus.py / ZEGGS_EMOTION)
    wav: Optional[Path] = None
    split: Optional[str] = None  # "train" / "val" when the release says; None: the builder decides
    group: str = ""            # takes that must share a split (a ZEGGS take and its mirror)

    @property
    def name(self) -> str:
        return self.path.stem


def _beat2_splits(lang_root: Path) -> dict[str, str]:
    f = lang_root / "train_test_split.csv"
    if not f.exists():
        return {}
    with open(f, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if rows and not {"id", "type"} <= set(rows[0]):
        raise ValueError(f"{f}: expected the columns id,type; got {','.join(rows[0])}")
    return {r["id"]: ("val" if r["type"].strip() in ("val", "test") else "train") for r in rows}


def _beside(path: Path, *folders: str) -> Optional[Path]:
    for cand in [path.with_suffix(".wav")] + [path.parent.parent / d / (path.stem + ".wav") for d in folders]:
        if cand.exists():
            return cand
    return None


def classify(path: Path, splits: Optional[dict] = None) -> Optional[Take]:
    """One motion file -> a Take, or None when the file is not motion (.npy that is not ZEGGS)."""
    stem, ext = path.stem, path.suffix.lower()
    if ext == ".npz":
        m = BEAT_NAME.match(stem)
        in_beat2 = path.parent.name.startswith("smplxflame")
        src = "beat2" if (m or in_beat2) else "npz"
        ident = f"beat2_{m.group(2)}" if m else (path.parent.name or "npz")
        split = (splits or {}).get(stem)
        return Take(path, "smplx", src, ident, wav=_beside(path, "wave16k"), split=split, group=stem)
    if ext == ".npy":
        m = ZEGGS_NAME.match(stem)
        if not m:
            return None
        return Take(path, "zeggs9", "zeggs", "zeggs_actress", m.group(2).lower(), _beside(path),
                    group=stem.replace("_mirror_x_", "_x_"))
    if ext != ".bvh":
        return None
    if m := ZEGGS_NAME.match(stem):
        return Take(path, "bvh", "zeggs", "zeggs_actress", m.group(2).lower(), _beside(path),
                    group=stem.replace("_mirror_x_", "_x_"))
    if m := BEAT_NAME.match(stem):
        return Take(path, "bvh", "beat", f"beat_{m.group(2)}", wav=_beside(path, "wave16k"), group=stem)
    if m := BANDAI_NAME.match(stem):
        return Take(path, "bvh", "bandai", "bandai", m.group(3), group=stem)
    if m := CMU_NAME.match(stem):
        return Take(path, "bvh", "cmu", f"cmu_{int(m.group(1))}", wav=_beside(path), group=stem)
    return Take(path, "bvh", "bvh", path.parent.name or "bvh", wav=_beside(path), group=stem)


def discover(root: Path) -> list[Take]:
    """Every motion take under root, sorted by path (a stable order for splits and shards)."""
    root = Path(root)
    if not root.exists():
        raise FileNotFoundError(f"{root}: no such folder")
    splits: dict[Path, dict] = {}
    takes = []
    for p in sorted(root.rglob("*")):
        if not p.is_file() or p.suffix.lower() not in (".bvh", ".npz", ".npy"):
            continue
        lang = p.parent.parent
        if p.suffix.lower() == ".npz" and lang not in splits:
            splits[lang] = _beat2_splits(lang)
        t = classify(p, splits.get(lang))
        if t is not None:
            takes.append(t)
    return takes


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print(__doc__)
        return 2
    try:
        takes = discover(Path(args[0]))
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    by: dict[str, list[Take]] = {}
    for t in takes:
        by.setdefault(t.source, []).append(t)
    for src, ts in sorted(by.items()):
        print(f"{src:7s} {len(ts):5d} takes, {sum(t.wav is not None for t in ts):5d} with speech, "
              f"{len({t.identity for t in ts}):3d} identities, held out by the release: "
              f"{sum(t.split == 'val' for t in ts)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
