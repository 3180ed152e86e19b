"""The shipped model must not read the microphone level as a cue: the same speech played 12 dB
quieter (a quiet microphone, or a mic-gain setting) should give gestures of about the same speed.
Before gain augmentation (train --gain-aug) the model (ft6) moved 1.49x as fast on the quieter
copy of both clips; the engine renders both copies here, and the test compares their joint speeds."""
import pathlib

import numpy as np
import pytest
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[2]
HELDOUT = ROOT.parent / "shared" / "data" / "paired" / "beat2" / "2_scott_0_2_2.wav"
CLIPS = {"sample": ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav", "heldout": HELDOUT}


def joint_speed(rep):
    from motus_train import fgd, metrics as M
    return float(M.joint_speed(fgd.eval_positions(rep)).mean())


@pytest.mark.parametrize("clip", sorted(CLIPS))
def test_gesture_speed_barely_depends_on_the_input_level(tmp_path, render_rep, clip):
    path = CLIPS[clip]
    if not path.exists():
        pytest.skip(f"{path} not present")
    a, sr = sf.read(path, dtype="float32")
    a = a[: 20 * sr]
    sf.write(tmp_path / "as_recorded.wav", a, sr)
    sf.write(tmp_path / "quiet.wav", a * np.float32(10 ** (-12 / 20)), sr)
    loud = joint_speed(render_rep(tmp_path / "as_recorded.wav"))
    quiet = joint_speed(render_rep(tmp_path / "quiet.wav"))
    print(f"{clip}: {quiet:.3f} m/s at -12 dB, {loud:.3f} m/s as recorded ({quiet / loud:.2f}x)")
    assert loud > 0.02 and quiet > 0.02                      # both move
    assert 1 / 1.25 < quiet / loud < 1.25, f"speed {quiet:.3f} m/s at -12 dB vs {loud:.3f} m/s as recorded"
