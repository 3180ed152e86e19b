"""The shipped model must hold its head like a person: never turned more than 100 degrees from
the chest. The Bandai reader once left the neck and head each turned 180 degrees about
themselves (the two cancel in the capture), and models trained on that learnt both ways of
holding the neck; mixing them turned the head backwards (ft6: 55 % of frames on ZEGGS speech,
ft8: 72 % on the bundled sample). Joint positions do not show it, only the rotations do, so this
renders speech through the engine and reads the BVH's neck and head rotations back."""
import pathlib

import numpy as np
import pytest
import soundfile as sf

from motus_train import skeleton as sk

ROOT = pathlib.Path(__file__).resolve().parents[2]
NECK, HEAD = (sk.canonical().bones_of("head")[i] for i in (0, 1))
SHARED = ROOT.parent / "shared" / "data" / "paired"
CASES = {  # speech, identity
    "sample": (ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav", "beat2_scott"),
    "beat2_heldout": (SHARED / "beat2" / "2_scott_0_2_2.wav", "beat2_scott"),
    "zeggs_heldout": (SHARED / "zeggs" / "067_Speech_2_x_1_0.wav", "zeggs_actress"),
}


def head_turn_degrees(rep):
    """Per frame, the angle of the head's rotation relative to the upper chest (Neck * Head)."""
    from motus_train import representation as R
    rot = {b: R.matrix_from_6d(rep[:, R.ROT6D_COLUMN[i]:R.ROT6D_COLUMN[i] + 6]) for b, i in (("Neck", NECK), ("Head", HEAD))}
    rel = rot["Neck"] @ rot["Head"]
    return np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)))


@pytest.mark.parametrize("case", sorted(CASES))
def test_head_never_turns_away_from_the_chest(tmp_path, render_rep, case):
    speech, identity = CASES[case]
    if not speech.exists():
        pytest.skip(f"{speech} not present")
    a, sr = sf.read(speech, dtype="float32")
    a = a[: 30 * sr]
    sf.write(tmp_path / "speech.wav", a, sr)
    turn = head_turn_degrees(render_rep(tmp_path / "speech.wav", "--identity", identity))
    assert len(turn) >= 0.95 * 30 * len(a) / sr   # every frame of the speech was read back
    assert turn.max() < 100.0, f"head turned {turn.max():.0f} degrees from the chest ({np.mean(turn > 100):.0%} of frames)"
