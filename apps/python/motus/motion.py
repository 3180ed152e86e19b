"""Motion on motus's canonical skeleton: what ``Model.render`` returns and the writers take."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Optional, Sequence, Union

import numpy as np

from ._native_loader import native

PathLike = Union[str, "os.PathLike[str]"]


@dataclass
class Motion:
    """A clip of poses.

    Attributes:
        fps: frames per second (30 for generated motion).
        rotations: (T, J, 4) float32 local rotations as quaternions x, y, z, w, relative to a T-pose
            with identity rest rotations; bone 0 (Hips) holds the world orientation. Canonical
            space: right-handed, Y up, facing +Z, metres.
        root_position: (T, 3) float32 Hips position in metres.
        face: (T, K) float32 expression weights in 0..1 (``face_names``), or None when the clip has
            no face (a converted capture).
    """

    fps: float
    rotations: np.ndarray
    root_position: np.ndarray
    face: Optional[np.ndarray] = None
    bones: list[str] = field(default_factory=lambda: list(native.bone_names()))
    face_names: list[str] = field(default_factory=lambda: list(native.face_names()))

    def __post_init__(self) -> None:
        self.rotations = np.ascontiguousarray(self.rotations, dtype=np.float32)
        self.root_position = np.ascontiguousarray(self.root_position, dtype=np.float32)
        if self.face is not None:
            self.face = np.ascontiguousarray(self.face, dtype=np.float32)

    @property
    def frames(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def seconds(self) -> float:
        return self.frames / self.fps if self.fps else 0.0

    @property
    def parents(self) -> list[int]:
        """Parent index of each bone (-1 for the root)."""
        return list(native.bone_parents())

    @classmethod
    def _from_native(cls, d: dict) -> "Motion":
        return cls(fps=float(d["fps"]), rotations=d["rotations"], root_position=d["root_position"], face=d["face"])

    @classmethod
    def from_file(cls, path: PathLike) -> "Motion":
        """Reads any motion ``motus convert`` reads: BVH on any skeleton, BEAT2 .npz (SMPL-X),
        ZEGGS 9-joint .npy; retargeted onto the canonical skeleton at the file's frame rate."""
        return cls._from_native(native.read_motion(os.fspath(path)))

    def to_bvh(self, path: PathLike) -> None:
        """Writes the clip as BVH, byte for byte what ``motus render --out-bvh`` writes."""
        native.write_bvh(self.rotations, self.root_position, self.fps, os.fspath(path))

    def to_npz(self, path: PathLike) -> None:
        """Writes rotations, root_position, face, fps, bones and face_names to a NumPy .npz."""
        native.write_npz(self.rotations, self.root_position, self.fps, self.face, os.fspath(path))

    def to_video(self, path: PathLike, avatar: Optional[PathLike] = None, size: Sequence[int] = (1280, 720),
                 audio: Optional[PathLike] = None) -> None:
        """Renders the clip headless (OSMesa) to an MP4, on the built-in avatar or a VRM/glTF one
        (retargeted to its proportions), with the speech muxed in when ``audio`` is given."""
        w, h = (int(v) for v in size)
        native.write_video(self.rotations, self.root_position, self.fps, self.face, os.fspath(path),
                           os.fspath(avatar) if avatar else "", w, h, os.fspath(audio) if audio else "")

    def __repr__(self) -> str:
        return f"Motion({self.frames} frames at {self.fps:g} fps, {len(self.bones)} bones)"
