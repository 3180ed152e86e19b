"""The shipped model must hold its head like a person: never turned more than 100 degrees from
the chest. The Bandai reader once left the neck and head each turned 180 degrees about
themselves (the two cancel in the capture), and models trained on that learnt both ways of
holding the neck; mixing them turned the head backwards (ft6: 55 % of frames on ZEGGS speech,
ft8: 72 % on the bundled sample). Joint positions do not show it, only the rotations do, so this
renders speech through the engine and reads the BVH's neck and head rotations back."""
import os
import pathlib
import subprocess

import numpy as np
import pytest
import soundfile as sf
from scipy.spatial.transform import Rotation

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
MODEL = pathlib.Path(os.environ.get("MOTUS_TEST_MODEL", ROOT / "assets/models/default.safetensors"))
SHARED = ROOT.parent / "shared" / "data" / "paired"
CASES = {  # speech, identity
    "sample": (ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav", "beat2_scott"),
    "beat2_heldout": (SHARED / "beat2" / "2_scott_0_2_2.wav", "beat2_scott"),
    "zeggs_heldout": (SHARED / "zeggs" / "067_Speech_2_x_1_0.wav", "zeggs_actress"),
}


def bvh_rotations(path, joints):
    """{joint: scipy Rotation over frames} from a motus BVH (ZXY Euler channels, degrees)."""
    lines = pathlib.Path(path).read_text().splitlines()
    names, counts = [], []
    for line in lines:
        w = line.split()
        if w[:1] and w[0] in ("ROOT", "JOINT"):
            names.append(w[1])
        if w[:1] == ["CHANNELS"]:
            counts.append(int(w[1]))
    start = lines.index("MOTION") + 3
    data = np.array([[float(x) for x in line.split()] for line in lines[start:] if line.strip()])
    offsets = np.cumsum([0] + counts)
    out = {}
    for j in joints:
        k = names.index(j)
        order = "".join(c[0] for c in lines[[i for i, l in enumerate(lines) if "CHANNELS" in l][k]].split()[-3:])
        out[j] = Rotation.from_euler(order.upper(), data[:, offsets[k + 1] - 3:offsets[k + 1]], degrees=True)
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_head_never_turns_away_from_the_chest(tmp_path, case):
    speech, identity = CASES[case]
    if not speech.exists():
        pytest.skip(f"{speech} not present")
    a, sr = sf.read(speech, dtype="float32")
    a = a[: 30 * sr]
    sf.write(tmp_path / "speech.wav", a, sr)
    out = tmp_path / "motion.bvh"
    r = subprocess.run([str(MOTUS), "render", "--model", str(MODEL), "--audio", str(tmp_path / "speech.wav"),
                        "--identity", identity, "--out-bvh", str(out), "--steps", "10"],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    rot = bvh_rotations(out, ("Neck", "Head"))
    turn = np.degrees((rot["Neck"] * rot["Head"]).magnitude())   # head relative to the upper chest
    assert len(turn) >= 0.95 * 30 * len(a) / sr   # every frame of the speech was read back
    assert turn.max() < 100.0, f"head turned {turn.max():.0f} degrees from the chest ({np.mean(turn > 100):.0%} of frames)"
