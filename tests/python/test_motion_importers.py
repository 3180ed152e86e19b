"""Python importers (BEAT2 SMPL-X .npz, ZEGGS 9-joint .npy), slerp resampling, LMM random
downsampling, FK retargeting checks on real files, and `python -m motus_train.data build` on a
tiny source tree. Real files come from ../shared/data beside the repo (never copied into it)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "training"))
from motus_train import importers, representation as rep, skeleton as sk  # noqa: E402
from motus_train.bvh import native, read_bvh  # noqa: E402

SHARED = Path(os.environ.get("MOTUS_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
BEAT2 = SHARED / "paired" / "beat2" / "2_scott_0_2_2.npz"
ZEGGS_NPY = SHARED / "paired" / "zeggs" / "001_Neutral_0_x_1_0.npy"
ZEGGS_MIRROR = SHARED / "paired" / "zeggs" / "001_Neutral_0_mirror_x_1_0.npy"
ZEGGS_BVH = SHARED / "paired" / "zeggs" / "067_Speech_2_x_1_0.bvh"
CMU = SHARED / "motion" / "cmu" / "131_01.bvh"
CMU_EXCERPT = REPO / "tests" / "data" / "motion" / "cmu_131_01_60f.bvh"
BANDAI_EXCERPT = REPO / "tests" / "data" / "motion" / "bandai_wave-both-hands_active_001_60f.bvh"
K = sk.canonical()


def need(*paths):
    for p in paths:
        if not p.exists():
            pytest.skip(f"{p} not available")


def angle_deg(a, b):
    """Per-row angle between rotations given as (...,4) xyzw arrays."""
    return np.degrees((Rotation.from_quat(a.reshape(-1, 4)).inv() * Rotation.from_quat(b.reshape(-1, 4))).magnitude())


def dir_angle_deg(u, v):
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((u * v).sum(-1), -1, 1)))


# ---- BEAT2 SMPL-X ---------------------------------------------------------------------------

def test_beat2_npz_copies_smplx_rotations_onto_the_canonical_bones():
    need(BEAT2)
    d = np.load(BEAT2)
    poses = d["poses"].astype(np.float64)
    c = importers.read_smplx_npz(BEAT2)
    assert c.frames == poses.shape[0] and c.fps == float(d["mocap_frame_rate"])
    assert [p for p, on in zip(sk.PARTS, c.parts) if not on] == ["face"]
    # joint for joint: SMPL-X 18 = left elbow, 40 = right index 1 (hand block 25 + 15)
    for smplx, bone in ((18, "LeftLowerArm"), (15, "Head"), (40, "RightIndexProximal"), (52, "RightThumbProximal")):
        want = Rotation.from_rotvec(poses[:, 3 * smplx:3 * smplx + 3]).as_quat()
        assert angle_deg(c.quats[:, K.index(bone)], want).max() < 1e-6, bone
    # BEAT2 is Y-up: hips stand at trans.y + the pelvis offset, a standing height
    assert np.allclose(c.root, d["trans"] + importers.SMPLX_PELVIS)
    assert 0.6 < np.median(c.root[:, 1]) < 1.3


def test_beat2_cpp_importer_agrees_with_python():
    need(BEAT2)
    py = importers.read_smplx_npz(BEAT2)
    cpp = native().read_motion(str(BEAT2))
    assert np.asarray(cpp["quats"]).shape == py.quats.shape
    assert angle_deg(np.asarray(cpp["quats"]), py.quats).max() < 1e-3
    assert np.abs(np.asarray(cpp["root"]) - py.root).max() < 1e-5
    assert list(cpp["parts"]) == list(py.parts) and cpp["fps"] == py.fps


# ---- ZEGGS 9-joint ---------------------------------------------------------------------------

ZEGGS_SEGMENTS = {  # canonical bone -> (its source joint, the source joint at its far end)
    "Spine": (1, 2), "RightUpperArm": (3, 4), "RightLowerArm": (4, 5), "LeftUpperArm": (6, 7), "LeftLowerArm": (7, 8),
}
ZEGGS_CHILD = {"Spine": "Chest", "RightUpperArm": "RightLowerArm", "RightLowerArm": "RightHand",
               "LeftUpperArm": "LeftLowerArm", "LeftLowerArm": "LeftHand"}


def test_zeggs9_npy_bone_directions_match_the_source_positions_by_fk():
    need(ZEGGS_NPY)
    a = np.load(ZEGGS_NPY)
    c = importers.read_zeggs9_npy(ZEGGS_NPY)
    assert c.frames == a.shape[0] and c.fps == 60.0
    assert [p for p, on in zip(sk.PARTS, c.parts) if on] == ["root", "spine", "left_arm", "right_arm"]
    P, _ = rep.forward_kinematics(c.root, c.quats)
    worst = {}
    for bone, (j0, j1) in ZEGGS_SEGMENTS.items():
        canon = P[:, K.index(ZEGGS_CHILD[bone])] - P[:, K.index(bone)]
        worst[bone] = dir_angle_deg(canon, a[:, j1, :3] - a[:, j0, :3]).max()
    assert max(worst.values()) < 5.0, worst
    assert c.meta["check_max_degrees"] < 5.0
    # no legs: root translation is scaled by arm length, so the hips keep about their real height
    # (the file is in metres already)
    assert abs(np.median(c.root[:, 1]) / np.median(a[:, 0, 1]) - 1) < 0.1


def test_zeggs9_cpp_importer_agrees_with_python():
    need(ZEGGS_NPY)
    py = importers.read_zeggs9_npy(ZEGGS_NPY)
    cpp = native().read_motion(str(ZEGGS_NPY))
    assert angle_deg(np.asarray(cpp["quats"]), py.quats).max() < 1e-3
    assert np.abs(np.asarray(cpp["root"]) - py.root).max() < 1e-5


def test_motus_convert_handles_npz_and_npy_like_python(tmp_path):
    motus = Path(os.environ.get("MOTUS_BUILD", REPO / "build")) / "bin" / "motus"
    if not motus.exists():
        pytest.skip(f"{motus} not built")
    for src, read in ((BEAT2, importers.read_smplx_npz), (ZEGGS_NPY, importers.read_zeggs9_npy)):
        need(src)
        out = tmp_path / (src.stem + ".bvh")
        r = subprocess.run([str(motus), "convert", str(src), str(out)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        back, py = read_bvh(out), read(src)
        assert back.frames == py.frames and back.fps == py.fps
        assert angle_deg(back.quats, py.quats).max() < 1e-3  # BVH text keeps 6 decimals of degrees
        assert np.abs(back.root - py.root).max() < 1e-5
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((4, 9, 6)))
    r = subprocess.run([str(motus), "convert", str(bad), str(tmp_path / "x.bvh")], capture_output=True, text=True)
    assert r.returncode == 1 and "(T,9,7)" in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr


# ---- BVH sources: FK direction checks on real files -------------------------------------------

@pytest.mark.parametrize("path", [CMU_EXCERPT, BANDAI_EXCERPT, CMU, ZEGGS_BVH], ids=lambda p: p.name)
def test_bvh_retarget_bone_directions_within_5_degrees(path):
    need(path)
    r = native().check_bvh(str(path))
    assert r["segments"] > 100
    assert r["max_degrees"] < 5.0, (r["worst_bone"], r["max_degrees"])
    for bone in ("Hips", "Spine", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand", "RightHand"):
        assert bone in r["map"]


# ---- frame-rate conversion ------------------------------------------------------------------

def test_resample_120_and_60_to_30_slerps_and_velocities_are_recomputed():
    c120 = read_bvh(CMU_EXCERPT)  # 60 frames at 120 fps, walking
    assert c120.fps == 120.0
    c30 = importers.resample(c120, 30.0)
    assert c30.fps == 30.0 and c30.frames == (c120.frames - 1) // 4 + 1
    # 30 fps frame k falls on 120 fps frame 4k: same pose
    assert angle_deg(c30.quats, c120.quats[::4]).max() < 1e-6
    assert np.abs(c30.root - c120.root[::4]).max() < 1e-9
    # 60 -> 30 through a 60 fps copy; and 120 -> 40 lands between source frames: slerp, not lerp
    c60 = rep.Clip(60.0, c120.root[::2], c120.quats[::2], c120.parts.copy())
    assert angle_deg(importers.resample(c60, 30.0).quats, c120.quats[::4]).max() < 1e-6
    c40 = importers.resample(c120, 40.0)
    q0, q1 = Rotation.from_quat(c120.quats[3]), Rotation.from_quat(c120.quats[6])
    # 40 fps frame 1 is at t = 1/40 = 120 fps frame 3; frame 2 (t = 0.05) is frame 6
    assert angle_deg(c40.quats[1], q0.as_quat()).max() < 1e-6 and angle_deg(c40.quats[2], q1.as_quat()).max() < 1e-6
    c80 = importers.resample(c120, 80.0)  # frame 1 at t = 1/80: half way between source frames 1 and 2
    a, b = Rotation.from_quat(c120.quats[1]), Rotation.from_quat(c120.quats[2])
    mid = c80.quats[1]
    assert np.allclose(angle_deg(mid, a.as_quat()), angle_deg(mid, b.as_quat()), atol=1e-6)
    assert np.allclose(np.linalg.norm(mid, axis=-1), 1.0)
    # velocities are per second: the walk's speed is the same at 120 and at 30 fps
    r120, r30 = rep.encode(c120), rep.encode(c30)
    v120 = np.linalg.norm(r120[1:, 1:3], axis=1).mean()
    v30 = np.linalg.norm(r30[1:, 1:3], axis=1).mean()
    assert v120 > 0.1 and abs(v30 / v120 - 1) < 0.05
    # and they are the 30 fps backward differences
    step = np.linalg.norm(np.diff(c30.root[:, [0, 2]], axis=0), axis=1) * 30.0
    assert np.allclose(np.linalg.norm(r30[1:, 1:3], axis=1), step, atol=1e-5)


def test_lmm_random_downsample_keeps_every_kth_frame():
    c = read_bvh(CMU_EXCERPT)
    seen = set()
    for seed in range(40):
        d = importers.random_downsample(c, np.random.default_rng(seed))
        k = int(round(c.fps / d.fps))
        seen.add(k)
        assert d.fps == c.fps / k
        if k == 1:
            assert d.frames == c.frames
            continue
        # some phase p: frames p, p+k, ...
        matches = [p for p in range(k) if d.frames == len(range(p, c.frames, k))
                   and np.array_equal(d.quats, c.quats[p::k]) and np.array_equal(d.root, c.root[p::k])]
        assert matches, (seed, k)
    assert seen == {1, 2, 3, 4}
    short = rep.Clip(30.0, c.root[:3], c.quats[:3], c.parts.copy())
    assert importers.random_downsample(short, np.random.default_rng(0), factors=(4,)).frames == 3


# ---- data build -----------------------------------------------------------------------------

def test_data_build_on_a_tiny_source_tree(tmp_path):
    need(BEAT2, ZEGGS_NPY, ZEGGS_MIRROR)
    src, out = tmp_path / "src", tmp_path / "out"
    (src / "paired" / "beat2").mkdir(parents=True)
    (src / "paired" / "zeggs").mkdir(parents=True)
    (src / "motion" / "cmu").mkdir(parents=True)
    # a short BEAT2 take (sliced into the temp dir only) with its wav beside it
    d = np.load(BEAT2)
    np.savez(src / "paired" / "beat2" / "2_scott_0_2_2.npz", poses=d["poses"][:90], trans=d["trans"][:90],
             mocap_frame_rate=d["mocap_frame_rate"])
    (src / "paired" / "beat2" / "2_scott_0_2_2.wav").symlink_to(BEAT2.with_suffix(".wav"))
    # ZEGGS (linked, never copied: no derivatives) and its mirrored copy, which must share its split
    (src / "paired" / "zeggs" / ZEGGS_NPY.name).symlink_to(ZEGGS_NPY)
    (src / "paired" / "zeggs" / ZEGGS_MIRROR.name).symlink_to(ZEGGS_MIRROR)
    (src / "motion" / "cmu" / "131_01.bvh").symlink_to(CMU_EXCERPT)
    env = dict(os.environ, PYTHONPATH=str(REPO / "training"))
    r = subprocess.run([sys.executable, "-m", "motus_train.data", "build", "--src", str(src), "--out", str(out)],
                       capture_output=True, text=True, env=env, cwd=REPO / "training", timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    m = json.loads((out / "manifest.json").read_text())
    assert m["errors"] == [] and m["rep_dim"] == rep.REP_DIM and m["fps"] == 30.0
    by = {Path(c["file"]).name: c for c in m["clips"]}
    assert set(by) == {"2_scott_0_2_2.npz", ZEGGS_NPY.name, ZEGGS_MIRROR.name, "131_01.bvh"}
    b, z, zm, cmu = by["2_scott_0_2_2.npz"], by[ZEGGS_NPY.name], by[ZEGGS_MIRROR.name], by["131_01.bvh"]
    assert (b["source"], b["licence"]) == ("beat2", "CC BY-NC 4.0")
    assert (z["source"], z["licence"]) == ("zeggs", "CC BY-NC-ND 4.0")
    assert cmu["source"] == "cmu" and "CMU" in cmu["licence"]
    assert b["parts"] == [p for p in sk.PARTS if p != "face"]
    assert z["parts"] == ["root", "spine", "left_arm", "right_arm"]
    assert "left_hand" not in cmu["parts"] and "left_leg" in cmu["parts"]
    assert b["wav"].endswith("2_scott_0_2_2.wav") and cmu["wav"] is None
    # minutes at 30 fps: BEAT2 90 frames; ZEGGS 60 -> 30; CMU 60 frames at 120 -> 15
    assert b["frames"] == 90 and cmu["frames"] == 15
    assert z["frames"] == (np.load(ZEGGS_NPY, mmap_mode="r").shape[0] - 1) // 2 + 1
    for c in m["clips"]:
        assert c["minutes"] == pytest.approx(c["frames"] / 30.0 / 60.0)
        assert c["split"] in ("train", "validation") and c["shard"] == f"{c['split']}-{c['source']}"
        s = np.load(out / "shards" / f"{c['shard']}.npz")
        off = s["offsets"]
        assert off[c["index"] + 1] - off[c["index"]] == c["frames"] and s["rep"].shape[1] == rep.REP_DIM
    assert z["split"] == zm["split"]  # split by file: the mirrored copy follows its original
    assert m["summary"]["zeggs"]["clips"] == 2
    assert m["summary"]["zeggs"]["minutes"] == pytest.approx(z["minutes"] + zm["minutes"])
    st = np.load(out / "stats.npz")
    assert st["mean"].shape == (rep.REP_DIM,) and (st["std"] > 0).all()
