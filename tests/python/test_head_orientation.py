"""The shipped model must hold its head like a person: never turned more than 100 degrees from
the chest. The Bandai reader once left the neck and head each turned 180 degrees about
themselves (the two cancel in the capture), and models trained on that learnt both ways of
holding the neck; mixing them turned the head backwards (ft6: 55 % of frames on ZEGGS speech,
ft8: 72 % on the bundled sample). Joint positions do not show it, only the rotations do, so this
renders speech through the engine and reads the BVH's neck and head rotations back."""
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
MODEL = pathlib.Path(os.environ.get("MOTUS_TEST_MODEL", ROOT / "assets/models/default.safetensors"))
sys.path.insert(0, str(ROOT / "training"))
from motus_train import skeleton as sk  # noqa: E402

NECK, HEAD = (sk.canonical().bones_of("head")[i] for i in (0, 1))
SHARED = ROOT.parent / "shared" / "data" / "paired"
CASES = {  # speech, identity
    "sample": (ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav", "beat2_scott"),
    "beat2_heldout": (SHARED / "beat2" / "2_scott_0_2_2.wav", "beat2_scott"),
    "zeggs_heldout": (SHARED / "zeggs" / "067_Speech_2_x_1_0.wav", "zeggs_actress"),
}


def head_turn_degrees(bvh):
    """Per frame, the angle of the head's rotation relative to the upper chest (Neck * Head), read
    back through the project's own BVH reader and motion representation."""
    from motus_train import eval as E, representation as R
    rep = E.read_reference(str(bvh), "bvh")
    rot = {b: R.matrix_from_6d(rep[:, R.ROT6D_COLUMN[i]:R.ROT6D_COLUMN[i] + 6])
           for b, i in (("Neck", NECK), ("Head", HEAD))}
    rel = rot["Neck"] @ rot["Head"]
    return np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)))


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
    turn = head_turn_degrees(out)
    assert len(turn) >= 0.95 * 30 * len(a) / sr   # every frame of the speech was read back
    assert turn.max() < 100.0, f"head turned {turn.max():.0f} degrees from the chest ({np.mean(turn > 100):.0%} of frames)"
