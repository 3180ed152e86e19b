"""Importers onto the canonical skeleton: BVH (C++ parser), BEAT2 SMPL-X .npz, ZEGGS 9-joint .npy;
and frame-rate conversion with slerp (60/120 -> 30, and LMM's random downsampling)."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from . import skeleton as sk
from .bvh import native, read_bvh  # noqa: F401  (re-exported)
from .representation import Clip

# SMPL-X joint order (55): body 0..21, jaw, eyes, then 15 per hand (index, middle, pinky, ring, thumb x 1..3).
SMPLX_TO_CANONICAL = {
    0: "Hips", 1: "LeftUpperLeg", 2: "RightUpperLeg", 3: "Spine", 4: "LeftLowerLeg", 5: "RightLowerLeg",
    6: "Chest", 7: "LeftFoot", 8: "RightFoot", 9: "UpperChest", 10: "LeftToes", 11: "RightToes", 12: "Neck",
    13: "LeftShoulder", 14: "RightShoulder", 15: "Head", 16: "LeftUpperArm", 17: "RightUpperArm",
    18: "LeftLowerArm", 19: "RightLowerArm", 20: "LeftHand", 21: "RightHand",
}
for side, base in (("Left", 25), ("Right", 40)):
    for f, finger in enumerate(("Index", "Middle", "Little", "Ring", "Thumb")):
        for g, seg in enumerate(("Proximal", "Intermediate", "Distal")):
            SMPLX_TO_CANONICAL[base + 3 * f + g] = f"{side}{finger}{seg}"
# The SMPL-X body model (not shipped) puts the neutral pelvis about 0.35 m below the origin of
# `trans`; BEAT2's root height is trans.y plus this.
SMPLX_PELVIS = np.array([0.0, -0.35, 0.0])


def _up_fix(hips: Rotation) -> Rotation:
    """World rotation taking the capture's up axis to +Y (AMASS-style files are Z-up)."""
    up = hips.apply([0.0, 1.0, 0.0]).mean(0)
    axis = int(np.argmax(np.abs(up)))
    if axis == 1:
        return Rotation.identity() if up[1] > 0 else Rotation.from_rotvec([np.pi, 0, 0])
    if axis == 2:
        return Rotation.from_rotvec([-np.pi / 2 if up[2] > 0 else np.pi / 2, 0, 0])
    return Rotation.from_rotvec([0, 0, np.pi / 2 if up[0] > 0 else -np.pi / 2])


def read_smplx_npz(path) -> Clip:
    """BEAT2 / AMASS-style SMPL-X .npz (poses (T,165) axis-angle, trans (T,3)). SMPL-X's rest pose
    is a T-pose with identity local rotations like the canonical one, so local rotations carry
    over joint for joint onto a canonical rest skeleton; jaw and eyes (face) are dropped."""
    d = np.load(path, allow_pickle=True)
    for key in ("poses", "trans"):
        if key not in d.files:
            raise ValueError(f"{path}: not an SMPL-X motion file (no '{key}')")
    poses, trans = d["poses"].astype(np.float64), d["trans"].astype(np.float64)
    if poses.ndim != 2 or poses.shape[1] != 165 or trans.shape != (poses.shape[0], 3):
        raise ValueError(f"{path}: expected poses (T,165) and trans (T,3), got {poses.shape} and {trans.shape}")
    if not (np.isfinite(poses).all() and np.isfinite(trans).all()):
        raise ValueError(f"{path}: non-finite values")
    T = poses.shape[0]
    if T == 0:
        raise ValueError(f"{path}: zero frames")
    fps = float(d["mocap_frame_rate"]) if "mocap_frame_rate" in d.files else 30.0
    aa = poses.reshape(T, 55, 3)
    quats = np.zeros((T, sk.N_BONES, 4))
    quats[..., 3] = 1.0
    k = sk.canonical()
    for j, name in SMPLX_TO_CANONICAL.items():
        quats[:, k.index(name)] = Rotation.from_rotvec(aa[:, j]).as_quat()
    hips = Rotation.from_quat(quats[:, 0])
    fix = _up_fix(hips)
    quats[:, 0] = (fix * hips).as_quat()
    root = fix.apply(trans + SMPLX_PELVIS) if fix.magnitude() > 0 else trans + SMPLX_PELVIS
    if fix.magnitude() > 0:  # Z-up captures put the floor at z=0: pelvis height is trans.z
        root = fix.apply(trans) + [0.0, 0.95 - np.median(fix.apply(trans)[:, 1]), 0.0]
    parts = np.ones(sk.N_PARTS, dtype=bool)
    parts[sk.PART_INDEX["face"]] = False
    return Clip(fps=fps, root=root, quats=quats, parts=parts, meta={"file": str(path)})


def read_zeggs9_npy(path) -> Clip:
    """ZEGGS 9-joint (T,9,7) global position (m) + quaternion (x,y,z,w): hips, spine, chest/neck,
    R shoulder, R elbow, R wrist, L shoulder, L elbow, L wrist. No head, legs or fingers."""
    a = np.load(path)
    if a.ndim != 3 or a.shape[1:] != (9, 7):
        raise ValueError(f"{path}: expected (T,9,7), got {a.shape}")
    if a.shape[0] == 0 or not np.isfinite(a).all():
        raise ValueError(f"{path}: zero frames or non-finite values")
    parents = [-1, 0, 1, 2, 3, 4, 2, 6, 7]
    names = ["Hips", "Spine", "Chest", "RightUpperArm", "RightLowerArm", "RightHand",
             "LeftUpperArm", "LeftLowerArm", "LeftHand"]
    pos, g = a[..., :3], Rotation.from_quat(a[..., 3:].reshape(-1, 4))
    T = a.shape[0]
    G = g.as_quat().reshape(T, 9, 4)
    local = np.zeros_like(G)
    trans = np.zeros((T, 9, 3))
    offsets = np.zeros((9, 3))
    for j, p in enumerate(parents):
        if p < 0:
            local[:, j] = G[:, j]
            trans[:, j] = pos[:, j]
            continue
        gp = Rotation.from_quat(G[:, p])
        local[:, j] = (gp.inv() * Rotation.from_quat(G[:, j])).as_quat()
        rel = gp.inv().apply(pos[:, j] - pos[:, p])
        offsets[j] = rel.mean(0)
        trans[:, j] = offsets[j]
    mapping = {n: i for i, n in enumerate(names)}
    d = native().retarget(names, parents, offsets, 60.0, local, trans, mapping, 1, str(path))
    from .bvh import clip_from_native
    c = clip_from_native(d)
    c.meta["check_max_degrees"] = float(d["check_max_degrees"])
    return c


def resample(clip: Clip, fps: float) -> Clip:
    """Frame-rate conversion: slerp for rotations, linear for the root. Velocities are part of the
    representation, so re-encode after resampling (they are recomputed there)."""
    if abs(clip.fps - fps) < 1e-9:
        return clip
    T = clip.frames
    t_src = np.arange(T) / clip.fps
    n = int(np.floor(t_src[-1] * fps + 1e-9)) + 1
    t_dst = np.arange(n) / fps
    root = np.stack([np.interp(t_dst, t_src, clip.root[:, i]) for i in range(3)], -1)
    quats = np.zeros((n, sk.N_BONES, 4))
    for j in range(sk.N_BONES):
        quats[:, j] = Slerp(t_src, Rotation.from_quat(clip.quats[:, j]))(t_dst).as_quat()
    return Clip(fps=fps, root=root, quats=quats, parts=clip.parts.copy(), meta=dict(clip.meta))


def random_downsample(clip: Clip, rng: np.random.Generator, factors=(1, 2, 3, 4)) -> Clip:
    """LMM pretraining augmentation: keep every k-th frame (k random) at fps / k, random phase."""
    k = int(rng.choice(factors))
    if k == 1 or clip.frames < 2 * k:
        return clip
    phase = int(rng.integers(k))
    return Clip(fps=clip.fps / k, root=clip.root[phase::k], quats=clip.quats[phase::k],
                parts=clip.parts.copy(), meta=dict(clip.meta))
