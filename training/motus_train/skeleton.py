"""The canonical humanoid, read from assets/skeleton/canonical.json (the same file the C++
runtime embeds). Bone names are Unity HumanBodyBones; rest pose is a T-pose with identity local
rotations, metres, Y up, facing +Z (right-handed: the character's left is +X)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

PARTS = ("root", "face", "head", "spine", "left_arm", "right_arm",
         "left_leg", "right_leg", "left_hand", "right_hand")
PART_INDEX = {p: i for i, p in enumerate(PARTS)}
N_PARTS = len(PARTS)
N_BONES = 52  # must match kCanonicalBones in runtime/motion/skeleton.h


def skeleton_path() -> Path:
    env = os.environ.get("MOTUS_SKELETON")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "assets" / "skeleton" / "canonical.json"


@dataclass(frozen=True)
class Skeleton:
    name: str
    version: int
    names: tuple[str, ...]
    parents: np.ndarray        # (J,) int, -1 for the root
    offsets: np.ndarray        # (J,3) float64, rest offset from the parent (root: world rest position)
    parts: np.ndarray          # (J,) int index into PARTS
    tips: dict                 # bone index -> (3,) end offset for leaf bones

    @property
    def size(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no bone named {name!r} in skeleton {self.name}") from None

    def bones_of(self, part: str) -> list[int]:
        p = PART_INDEX[part]
        return [i for i in range(self.size) if self.parts[i] == p]

    def children(self, bone: int) -> list[int]:
        return [i for i in range(self.size) if self.parents[i] == bone]


def parse_skeleton(doc: dict, source: str = "skeleton") -> Skeleton:
    names, parents, offsets, parts, tips = [], [], [], [], {}
    for b in doc["bones"]:
        name = b["name"]
        if name in names:
            raise ValueError(f"{source}: bone {name} is defined twice")
        par = b.get("parent")
        if par is None:
            if names:
                raise ValueError(f"{source}: bone {name} has no parent; only the first bone may be the root")
            parents.append(-1)
        else:
            if par not in names:
                raise ValueError(f"{source}: bone {name}: parent {par} must come before it")
            parents.append(names.index(par))
        if b.get("part") not in PART_INDEX:
            raise ValueError(f"{source}: bone {name}: unknown part {b.get('part')!r}")
        parts.append(PART_INDEX[b["part"]])
        offsets.append([float(v) for v in b["offset"]])
        if "tip" in b:
            tips[len(names)] = np.asarray(b["tip"], dtype=np.float64)
        names.append(name)
    return Skeleton(doc.get("name", "skeleton"), int(doc.get("version", 0)), tuple(names),
                    np.asarray(parents, dtype=np.int64), np.asarray(offsets, dtype=np.float64),
                    np.asarray(parts, dtype=np.int64), tips)


@lru_cache(maxsize=1)
def canonical() -> Skeleton:
    path = skeleton_path()
    with open(path) as f:
        s = parse_skeleton(json.load(f), str(path))
    if s.size != N_BONES:
        raise RuntimeError(f"{path}: {s.size} bones, expected {N_BONES}")
    return s


def bone_index(name: str) -> int:
    return canonical().index(name)
