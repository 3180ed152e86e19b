"""BVH import/export through the C++ runtime (one parser and one retargeter for both sides): the
pybind module motus_motion_native, found where native.py finds every binding."""
from __future__ import annotations

import numpy as np

from .native import load_native
from .representation import Clip


def native():
    """The motus_motion_native module (raises ImportError saying where it looked)."""
    return load_native("motion_native")


def clip_from_native(d: dict) -> Clip:
    return Clip(fps=float(d["fps"]), root=np.asarray(d["root"]), quats=np.asarray(d["quats"]),
                parts=np.asarray(d["parts"], dtype=bool), meta=dict(d["meta"]))


def read_bvh(path) -> Clip:
    """A BVH file retargeted to the canonical skeleton (C++ motus::read_bvh)."""
    return clip_from_native(native().read_bvh(str(path)))


def write_bvh(clip: Clip, path) -> None:
    native().write_bvh(str(path), clip.fps, np.asarray(clip.root, np.float64), np.asarray(clip.quats, np.float64))
