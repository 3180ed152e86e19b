"""Automatic bone mapping for skeletons never seen before: small BVH files written here with
Mixamo, Reallusion CC, UE-style _l/_r and SMPL joint names map onto the canonical humanoid,
convert (C++ importer and `motus convert`) with bone directions matching the source by FK; unknown
names map by the skeleton's shape; an unmappable one fails with one line listing the missing bones."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "training"))
from motus_train.bvh import native, read_bvh  # noqa: E402

# A generic humanoid in T-pose (cm): key, parent key, offset. Names per convention below.
BODY = [
    ("hips", None, (0, 95, 0)), ("spine", "hips", (0, 10, 0)), ("chest", "spine", (0, 12, 0)),
    ("upperchest", "chest", (0, 12, 0)), ("neck", "upperchest", (0, 14, 0)), ("head", "neck", (0, 9, 0)),
    ("l_shoulder", "upperchest", (4, 10, 0)), ("l_arm", "l_shoulder", (12, 0, 0)), ("l_forearm", "l_arm", (28, 0, 0)),
    ("l_hand", "l_forearm", (25, 0, 0)),
    ("r_shoulder", "upperchest", (-4, 10, 0)), ("r_arm", "r_shoulder", (-12, 0, 0)), ("r_forearm", "r_arm", (-28, 0, 0)),
    ("r_hand", "r_forearm", (-25, 0, 0)),
    ("l_thigh", "hips", (9, -6, 0)), ("l_shin", "l_thigh", (0, -42, 0)), ("l_foot", "l_shin", (0, -42, 0)),
    ("l_toe", "l_foot", (0, -6, 13)),
    ("r_thigh", "hips", (-9, -6, 0)), ("r_shin", "r_thigh", (0, -42, 0)), ("r_foot", "r_shin", (0, -42, 0)),
    ("r_toe", "r_foot", (0, -6, 13)),
]
FINGERS = ["thumb", "index", "middle", "ring", "pinky"]


def with_fingers():
    j = list(BODY)
    for side, sx in (("l", 1), ("r", -1)):
        for f, finger in enumerate(FINGERS):
            parent = f"{side}_hand"
            for g in range(3):
                off = (sx * (4 if g == 0 else 3), 0, (f - 2) * 2 if g == 0 else 0)
                j.append((f"{side}_{finger}{g + 1}", parent, off))
                parent = f"{side}_{finger}{g + 1}"
    return j


def mixamo(k):
    base = {"hips": "Hips", "spine": "Spine", "chest": "Spine1", "upperchest": "Spine2", "neck": "Neck", "head": "Head",
            "shoulder": "Shoulder", "arm": "Arm", "forearm": "ForeArm", "hand": "Hand", "thigh": "UpLeg",
            "shin": "Leg", "foot": "Foot", "toe": "ToeBase"}
    if "_" not in k:
        return "mixamorig:" + base[k]
    side, rest = k.split("_")
    s = "Left" if side == "l" else "Right"
    if rest[:-1] in FINGERS:
        return f"mixamorig:{s}Hand{rest[:-1].capitalize()}{rest[-1]}"
    return f"mixamorig:{s}{base[rest]}"


def reallusion(k):
    base = {"hips": "Hip", "spine": "Waist", "chest": "Spine01", "upperchest": "Spine02", "neck": "NeckTwist01",
            "head": "Head", "shoulder": "Clavicle", "arm": "Upperarm", "forearm": "Forearm", "hand": "Hand",
            "thigh": "Thigh", "shin": "Calf", "foot": "Foot", "toe": "ToeBase"}
    if "_" not in k:
        return "CC_Base_" + base[k]
    side, rest = k.split("_")
    if rest[:-1] in FINGERS:
        return f"CC_Base_{side.upper()}_{rest[:-1].capitalize()}{rest[-1]}"
    return f"CC_Base_{side.upper()}_{base[rest]}"


def unreal(k):  # _l / _r suffixes
    base = {"hips": "pelvis", "spine": "spine_01", "chest": "spine_02", "upperchest": "spine_03", "neck": "neck_01",
            "head": "head", "shoulder": "clavicle", "arm": "upperarm", "forearm": "lowerarm", "hand": "hand",
            "thigh": "thigh", "shin": "calf", "foot": "foot", "toe": "ball"}
    if "_" not in k:
        return base[k]
    side, rest = k.split("_")
    if rest[:-1] in FINGERS:
        return f"{rest[:-1]}_0{rest[-1]}_{side}"
    return f"{base[rest]}_{side}"


def smpl(k):
    base = {"hips": "pelvis", "spine": "spine1", "chest": "spine2", "upperchest": "spine3", "neck": "neck",
            "head": "head", "shoulder": "collar", "arm": "shoulder", "forearm": "elbow", "hand": "wrist",
            "thigh": "hip", "shin": "knee", "foot": "ankle", "toe": "foot"}
    if "_" not in k:
        return base[k]
    side, rest = k.split("_")
    return ("left_" if side == "l" else "right_") + base[rest]


def write_bvh(path, joints, name, frames=12):
    """T-pose hierarchy plus frames that lower the arms, bend elbows and knees and walk forward."""
    children = {}
    for key, parent, _ in joints:
        children.setdefault(parent, []).append(key)
    off = {key: o for key, _, o in joints}
    order, lines = [], ["HIERARCHY"]

    def emit(key, depth):
        order.append(key)
        t = "\t" * depth
        lines.append(f"{t}{'ROOT' if depth == 0 else 'JOINT'} {name(key)}")
        lines.append(t + "{")
        lines.append(f"{t}\tOFFSET {off[key][0]} {off[key][1]} {off[key][2]}")
        lines.append(f"{t}\tCHANNELS " + ("6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if depth == 0
                                          else "3 Zrotation Xrotation Yrotation"))
        kids = children.get(key, [])
        for c in kids:
            emit(c, depth + 1)
        if not kids:
            lines.extend([f"{t}\tEnd Site", t + "\t{", f"{t}\t\tOFFSET 0 3 0", t + "\t}"])
        lines.append(t + "}")

    emit("hips", 0)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    for f in range(frames):
        s = f / (frames - 1)
        vals = []
        for key in order:
            z = x = y = 0.0
            if key == "l_arm":
                z = -60 * s
            if key == "r_arm":
                z = 60 * s
            if key == "l_forearm":
                y = -50 * s  # elbow flexion: forearm toward +Z
            if key == "r_forearm":
                y = 50 * s
            if key in ("l_shin", "r_shin"):
                x = 40 * s  # knee flexion: shin toward -Z
            if key == "spine":
                y = 10 * s
            vals += ([0.0, 95.0, 30.0 * s] if key == "hips" else []) + [z, x, y]
        lines.append(" ".join(f"{v:.4f}" for v in vals))
    Path(path).write_text("\n".join(lines) + "\n")
    return [name(k) for k in order]


CONVENTIONS = {"mixamo": (mixamo, True), "reallusion": (reallusion, True), "unreal_l_r": (unreal, True),
               "smpl": (smpl, False)}


@pytest.mark.parametrize("conv", list(CONVENTIONS))
def test_unseen_skeleton_maps_and_converts(conv, tmp_path):
    name, fingers = CONVENTIONS[conv]
    joints = with_fingers() if fingers else BODY
    path = tmp_path / f"{conv}.bvh"
    write_bvh(path, joints, name)
    r = native().check_bvh(str(path))
    expect = {"Hips": "hips", "Spine": "spine", "Chest": "chest", "UpperChest": "upperchest", "Neck": "neck",
              "Head": "head", "LeftShoulder": "l_shoulder", "LeftUpperArm": "l_arm", "LeftLowerArm": "l_forearm",
              "LeftHand": "l_hand", "RightUpperArm": "r_arm", "RightLowerArm": "r_forearm", "RightHand": "r_hand",
              "LeftUpperLeg": "l_thigh", "LeftLowerLeg": "l_shin", "LeftFoot": "l_foot", "LeftToes": "l_toe",
              "RightUpperLeg": "r_thigh", "RightLowerLeg": "r_shin", "RightFoot": "r_foot", "RightToes": "r_toe"}
    if fingers:
        expect.update({"LeftIndexProximal": "l_index1", "LeftIndexDistal": "l_index3", "RightLittleIntermediate": "r_pinky2",
                       "RightThumbProximal": "r_thumb1"})
    for canon, key in expect.items():
        assert r["map"].get(canon) == name(key), (canon, r["map"].get(canon))
    assert r["max_degrees"] < 5.0, (r["worst_bone"], r["max_degrees"])
    c = read_bvh(path)
    parts = dict(zip(["root", "face", "head", "spine", "left_arm", "right_arm", "left_leg", "right_leg", "left_hand",
                      "right_hand"], c.parts))
    assert parts["left_leg"] and parts["right_arm"] and parts["head"] and parts["left_hand"] == fingers
    # The elbow bends about the canonical hinge (-Y for the left arm), whatever the names.
    from scipy.spatial.transform import Rotation
    from motus_train import skeleton as sk
    q = Rotation.from_quat(c.quats[-1, sk.bone_index("LeftLowerArm")])
    assert np.degrees(q.magnitude()) == pytest.approx(50, abs=1)
    assert np.dot(q.as_rotvec() / q.magnitude(), [0, -1, 0]) > np.cos(np.radians(5))
    motus = Path(os.environ.get("MOTUS_BUILD", REPO / "build")) / "bin" / "motus"
    if motus.exists():
        out = tmp_path / "out.bvh"
        p = subprocess.run([str(motus), "convert", str(path), str(out)], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert read_bvh(out).frames == 12


def test_unknown_names_map_by_the_skeletons_shape(tmp_path):
    # Names no convention knows: the hierarchy and the rest pose still identify the bones.
    rename = {"head": "Skull", "l_arm": "Wing_A", "r_forearm": "Wing_B"}
    path = tmp_path / "creature.bvh"
    write_bvh(path, BODY, lambda k: rename.get(k, mixamo(k)))
    r = native().check_bvh(str(path))
    assert r["map"]["Head"] == "Skull" and r["map"]["LeftUpperArm"] == "Wing_A" and r["map"]["RightLowerArm"] == "Wing_B"
    assert r["max_degrees"] < 5.0, (r["worst_bone"], r["max_degrees"])


def test_unmappable_skeleton_lists_the_missing_bones(tmp_path):
    # No arms and an unknown head name: neither the names nor the shape find a humanoid's upper body.
    armless = [j for j in BODY if not any(j[0].startswith(p) for p in ("l_shoulder", "l_arm", "l_forearm", "l_hand",
                                                                       "r_shoulder", "r_arm", "r_forearm", "r_hand"))]
    path = tmp_path / "creature.bvh"
    write_bvh(path, armless, lambda k: {"head": "Skull"}.get(k, mixamo(k)))
    with pytest.raises(ValueError) as e:
        native().check_bvh(str(path))
    msg = str(e.value)
    assert "creature.bvh" in msg and "\n" not in msg
    missing = msg.split("no joint found for")[1]
    # the spine joints are found on the path from the hips to the head, so no head, no spine
    assert {b.strip() for b in missing.split(",")} == {"Spine", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand",
                                                       "RightUpperArm", "RightLowerArm", "RightHand"}, msg
    motus = Path(os.environ.get("MOTUS_BUILD", REPO / "build")) / "bin" / "motus"
    if motus.exists():
        p = subprocess.run([str(motus), "convert", str(path), str(tmp_path / "x.bvh")], capture_output=True, text=True)
        assert p.returncode == 1 and "LeftUpperArm" in p.stderr and p.stderr.strip().count("\n") == 0
