"""BVH import/export through the C++ runtime (one parser and one retargeter for both sides):
the pybind module motus_motion_native from $MOTUS_BUILD/python, else the newest
/work/main/build*/python (repo-relative)."""
from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

import numpy as np

from .representation import Clip

_REPO = Path(__file__).resolve().parents[2]


def native():
    """The motus_motion_native module (raises ImportError saying where it looked)."""
    if "motus_motion_native" in sys.modules:
        return sys.modules["motus_motion_native"]
    dirs = []
    if os.environ.get("MOTUS_BUILD"):
        dirs.append(Path(os.environ["MOTUS_BUILD"]) / "python")
    found = sorted(_REPO.glob("build*/python/motus_motion_native*.so"), key=lambda p: p.stat().st_mtime, reverse=True)
    dirs += [p.parent for p in found]
    for d in dirs:
        if any(d.glob("motus_motion_native*.so")):
            sys.path.insert(0, str(d))
            try:
                return importlib.import_module("motus_motion_native")
            finally:
                sys.path.remove(str(d))
    raise ImportError("motus_motion_native not built: build the target motus_motion_native "
                      f"(looked in {[str(d) for d in dirs] or '$MOTUS_BUILD/python, build*/python'})")


def clip_from_native(d: dict) -> Clip:
    return Clip(fps=float(d["fps"]), root=np.asarray(d["root"]), quats=np.asarray(d["quats"]),
                parts=np.asarray(d["parts"], dtype=bool), meta=dict(d["meta"]))


def read_bvh(path) -> Clip:
    """A BVH file retargeted to the canonical skeleton (C++ motus::read_bvh)."""
    return clip_from_native(native().read_bvh(str(path)))


def write_bvh(clip: Clip, path) -> None:
    native().write_bvh(str(path), clip.fps, np.asarray(clip.root, np.float64), np.asarray(clip.quats, np.float64))
