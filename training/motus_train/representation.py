"""The model's motion representation: the Python twin of runtime/motion/representation.h.

Per frame, kRepDim = 316 columns grouped by LMM body part (contiguous per part, PARTS order):
  root   [0] yaw rate of the Hips heading about +Y (rad/s), [1:3] Hips XZ velocity in the current
         heading frame (m/s; x = character's left, z = forward), [3] Hips height (m),
         [4:10] Hips rotation with the heading removed (6D)
  face   no columns yet
  others 6D local rotation of each bone of the part, bones in skeleton order
6D = first two columns of the rotation matrix, (c0.xyz, c1.xyz). Velocities are backward
differences times fps; frame 0 repeats frame 1's. decode(encode(clip), start=root_start(clip))
reproduces the clip (<= 1e-5). Quaternions in Python are scalar-last (x, y, z, w), as scipy.

numpy functions work in float64 (data building, tests); the torch functions are differentiable
(losses: rotations from 6D, forward-kinematics positions).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from . import skeleton as sk

ROOT_COLUMNS = 10
N_BONES = sk.N_BONES
REP_DIM = ROOT_COLUMNS + 6 * (N_BONES - 1)
REP_VERSION = 1


def _layout():
    s = sk.canonical()
    parts, rot6d, col = {}, np.zeros(N_BONES, dtype=np.int64), 0
    for p, name in enumerate(sk.PARTS):
        begin = col
        if name == "root":
            rot6d[0] = col + 4
            col += ROOT_COLUMNS
        for b in s.bones_of(name):
            if b == 0:
                continue
            rot6d[b] = col
            col += 6
        parts[name] = (begin, col)
    assert col == REP_DIM, (col, REP_DIM)
    return parts, rot6d


PART_COLUMNS, ROT6D_COLUMN = _layout()   # {part: (begin, end)}, (J,) first column of each 6D block


def part_column_mask(parts_present) -> np.ndarray:
    """(REP_DIM,) bool: the columns of the given parts, given as a bool array over PARTS or as
    an iterable of part names."""
    if isinstance(parts_present, np.ndarray) and parts_present.dtype == bool:
        on = [bool(v) for v in parts_present]
    else:
        names = set(parts_present)
        on = [n in names for n in sk.PARTS]
    m = np.zeros(REP_DIM, dtype=bool)
    for name, flag in zip(sk.PARTS, on):
        if flag:
            b, e = PART_COLUMNS[name]
            m[b:e] = True
    return m


@dataclass
class Clip:
    """Motion on the canonical skeleton (MotionClip in C++)."""
    fps: float
    root: np.ndarray                  # (T,3) Hips world position, metres
    quats: np.ndarray                 # (T,J,4) local rotations, x y z w
    parts: np.ndarray = field(default_factory=lambda: np.ones(sk.N_PARTS, dtype=bool))
    meta: dict = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return int(self.root.shape[0])

    @property
    def seconds(self) -> float:
        return self.frames / self.fps


def heading_yaw(q_hips: np.ndarray) -> np.ndarray:
    """Yaw (rad about +Y) of the Hips' +Z axis projected on XZ; q: (...,4) xyzw."""
    f = Rotation.from_quat(q_hips.reshape(-1, 4)).apply([0.0, 0.0, 1.0])
    return np.arctan2(f[:, 0], f[:, 2]).reshape(q_hips.shape[:-1])


def root_start(clip: Clip) -> tuple[float, float, float]:
    """(x, z, yaw) of frame 0: what decode needs to put the clip back where it was."""
    return float(clip.root[0, 0]), float(clip.root[0, 2]), float(heading_yaw(clip.quats[0, 0]))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def matrix_to_6d(m: np.ndarray) -> np.ndarray:
    """(...,3,3) -> (...,6): first two columns."""
    return np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)


def matrix_from_6d(d6: np.ndarray) -> np.ndarray:
    a, b = d6[..., 0:3], d6[..., 3:6]
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - np.sum(a * b, axis=-1, keepdims=True) * a
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.stack([a, b, np.cross(a, b)], axis=-1)


def _yaw_rot(yaw):
    return Rotation.from_rotvec(np.stack([np.zeros_like(yaw), yaw, np.zeros_like(yaw)], -1))


def encode(clip: Clip) -> np.ndarray:
    """Clip -> (T, REP_DIM) float64."""
    T = clip.frames
    rep = np.zeros((T, REP_DIM), dtype=np.float64)
    if T == 0:
        return rep
    yaw = heading_yaw(clip.quats[:, 0])
    if T > 1:
        dyaw = _wrap(np.diff(yaw))
        d = np.diff(clip.root.astype(np.float64), axis=0)
        c, s = np.cos(yaw[1:]), np.sin(yaw[1:])
        lx, lz = c * d[:, 0] - s * d[:, 2], s * d[:, 0] + c * d[:, 2]
        vel = np.stack([dyaw, lx, lz], -1) * clip.fps
        rep[1:, 0:3] = vel
        rep[0, 0:3] = vel[0]
    rep[:, 3] = clip.root[:, 1]
    local_root = _yaw_rot(yaw).inv() * Rotation.from_quat(clip.quats[:, 0])
    rep[:, 4:10] = matrix_to_6d(local_root.as_matrix())
    m = Rotation.from_quat(clip.quats[:, 1:].reshape(-1, 4)).as_matrix().reshape(T, N_BONES - 1, 3, 3)
    d6 = matrix_to_6d(m)
    for b in range(1, N_BONES):
        c0 = ROT6D_COLUMN[b]
        rep[:, c0:c0 + 6] = d6[:, b - 1]
    return rep


def decode(rep: np.ndarray, fps: float, start=(0.0, 0.0, 0.0)) -> Clip:
    """(T, REP_DIM) -> Clip (parts all marked present; the caller knows better)."""
    rep = np.asarray(rep, dtype=np.float64)
    if rep.ndim != 2 or rep.shape[1] != REP_DIM:
        raise ValueError(f"motion representation must be (T, {REP_DIM}), got {rep.shape}")
    T = rep.shape[0]
    x0, z0, yaw0 = start
    steps = rep[:, 0:3] / fps
    steps[0] = 0.0
    yaw = yaw0 + np.cumsum(steps[:, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    dx = c * steps[:, 1] + s * steps[:, 2]
    dz = -s * steps[:, 1] + c * steps[:, 2]
    root = np.stack([x0 + np.cumsum(dx), rep[:, 3], z0 + np.cumsum(dz)], -1)
    quats = np.zeros((T, N_BONES, 4))
    hips = _yaw_rot(yaw) * Rotation.from_matrix(matrix_from_6d(rep[:, 4:10]))
    quats[:, 0] = hips.as_quat()
    cols = np.stack([rep[:, ROT6D_COLUMN[b]:ROT6D_COLUMN[b] + 6] for b in range(1, N_BONES)], 1)
    quats[:, 1:] = Rotation.from_matrix(matrix_from_6d(cols).reshape(-1, 3, 3)).as_quat().reshape(T, N_BONES - 1, 4)
    return Clip(fps=fps, root=root, quats=quats)


def forward_kinematics(root: np.ndarray, quats: np.ndarray):
    """World positions (T,J,3) and rotations (T,J,3,3) on the canonical skeleton."""
    s = sk.canonical()
    T = root.shape[0]
    R = Rotation.from_quat(quats.reshape(-1, 4)).as_matrix().reshape(T, N_BONES, 3, 3)
    G = np.zeros_like(R)
    P = np.zeros((T, N_BONES, 3))
    for j in range(N_BONES):
        p = s.parents[j]
        if p < 0:
            G[:, j], P[:, j] = R[:, j], root
        else:
            G[:, j] = G[:, p] @ R[:, j]
            P[:, j] = P[:, p] + G[:, p] @ s.offsets[j]
    return P, G


# ---- normalisation statistics ----------------------------------------------------------------

@dataclass
class Stats:
    mean: np.ndarray   # (REP_DIM,) float32
    std: np.ndarray    # (REP_DIM,) float32

    def normalize(self, rep):
        return (rep - self.mean) / self.std

    def denormalize(self, rep):
        return rep * self.std + self.mean


def compute_stats(reps, parts_list, min_std: float = 1e-2) -> Stats:
    """Per-column mean/std over clips, each column only over clips that captured its part
    (a missing part's identity rotations would otherwise bias the statistics). Columns with no
    data get mean 0 / std 1; std is floored at min_std so near-constant columns stay finite."""
    s1 = np.zeros(REP_DIM)
    s2 = np.zeros(REP_DIM)
    n = np.zeros(REP_DIM)
    for rep, parts in zip(reps, parts_list):
        m = part_column_mask(np.asarray(parts, dtype=bool))
        r = np.asarray(rep, dtype=np.float64)
        s1[m] += r[:, m].sum(0)
        s2[m] += (r[:, m] ** 2).sum(0)
        n[m] += r.shape[0]
    mean = np.where(n > 0, s1 / np.maximum(n, 1), 0.0)
    var = np.where(n > 0, s2 / np.maximum(n, 1) - mean ** 2, 1.0)
    std = np.maximum(np.sqrt(np.maximum(var, 0.0)), min_std)
    return Stats(mean.astype(np.float32), std.astype(np.float32))


# ---- torch: differentiable pieces for losses --------------------------------------------------

def torch_matrix_from_6d(d6):
    import torch
    a, b = d6[..., 0:3], d6[..., 3:6]
    a = torch.nn.functional.normalize(a, dim=-1)
    b = torch.nn.functional.normalize(b - (a * b).sum(-1, keepdim=True) * a, dim=-1)
    return torch.stack([a, b, torch.cross(a, b, dim=-1)], dim=-1)


def torch_local_positions(rep):
    """(...,T,REP_DIM) de-normalised rep -> (...,T,J,3) joint positions in the root's heading
    frame (Hips at (0, height, 0), facing +Z): forward kinematics for position losses."""
    import torch
    s = sk.canonical()
    offsets = torch.as_tensor(s.offsets, dtype=rep.dtype, device=rep.device)
    mats = [torch_matrix_from_6d(rep[..., ROT6D_COLUMN[b]:ROT6D_COLUMN[b] + 6]) for b in range(N_BONES)]
    G, P = [None] * N_BONES, [None] * N_BONES
    zero = torch.zeros_like(rep[..., 0])
    for j in range(N_BONES):
        p = int(s.parents[j])
        if p < 0:
            G[j] = mats[j]
            P[j] = torch.stack([zero, rep[..., 3], zero], -1)
        else:
            G[j] = G[p] @ mats[j]
            P[j] = P[p] + (G[p] @ offsets[j].unsqueeze(-1)).squeeze(-1)
    return torch.stack(P, dim=-2)


# ---- mirroring (augmentation) -----------------------------------------------------------------

def _mirror_bone_map() -> np.ndarray:
    s = sk.canonical()
    swap = lambda n: n.replace("Left", "\0").replace("Right", "Left").replace("\0", "Right")
    return np.array([s.index(swap(n)) for n in s.names])


def mirror(rep: np.ndarray) -> np.ndarray:
    """The motion reflected through the character's sagittal plane (x -> -x): left and right bones
    swap, each local rotation R becomes M R M with M = diag(-1, 1, 1), so a 6D block (c0, c1) becomes
    (c0x, -c0y, -c0z, -c1x, c1y, c1z); the yaw rate and the sideways root velocity change sign.
    What ZEGGS ships as `_mirror_` takes, for any capture (the canonical T-pose is symmetric)."""
    rep = np.asarray(rep)
    out = rep.copy()
    out[..., 0] = -rep[..., 0]
    out[..., 1] = -rep[..., 1]
    sign = np.array([1, -1, -1, -1, 1, 1], rep.dtype)
    out[..., 4:10] = rep[..., 4:10] * sign
    for j, k in enumerate(_mirror_bone_map()):
        a, b = ROT6D_COLUMN[j], ROT6D_COLUMN[k]
        out[..., a:a + 6] = rep[..., b:b + 6] * sign
    return out


def mirror_parts(parts: np.ndarray) -> np.ndarray:
    """Part availability of the mirrored capture (left and right parts swap)."""
    names = list(sk.PARTS)
    swap = lambda n: n.replace("left", "\0").replace("right", "left").replace("\0", "right")
    return np.asarray(parts)[[names.index(swap(n)) for n in names]]
