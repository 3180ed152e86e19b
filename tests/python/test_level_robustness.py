"""The shipped model must not read the microphone level as a cue: the same speech played 12 dB
quieter (a quiet microphone, or a mic-gain setting) should give gestures of about the same speed.
Before gain augmentation (train --gain-aug) the model (ft6) moved 1.49x as fast on the quieter
copy of both clips; the engine renders both copies here, and the test compares their joint speeds."""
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
HELDOUT = ROOT.parent / "shared" / "data" / "paired" / "beat2" / "2_scott_0_2_2.wav"
CLIPS = {"sample": ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav", "heldout": HELDOUT}


def joint_speed(bvh):
    from motus_train import eval as E, fgd, metrics as M
    return float(M.joint_speed(fgd.eval_positions(E.read_reference(str(bvh), "bvh"))).mean())


def render_speed(tmp_path, audio, name):
    out = tmp_path / f"{name}.bvh"
    r = subprocess.run([str(MOTUS), "render", "--model", str(MODEL), "--audio", str(audio), "--out-bvh", str(out),
                        "--steps", "10"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return joint_speed(out)


@pytest.mark.parametrize("clip", sorted(CLIPS))
def test_gesture_speed_barely_depends_on_the_input_level(tmp_path, clip):
    path = CLIPS[clip]
    if not path.exists():
        pytest.skip(f"{path} not present")
    a, sr = sf.read(path, dtype="float32")
    a = a[: 20 * sr]
    sf.write(tmp_path / "as_recorded.wav", a, sr)
    sf.write(tmp_path / "quiet.wav", a * np.float32(10 ** (-12 / 20)), sr)
    loud = render_speed(tmp_path, tmp_path / "as_recorded.wav", "as_recorded")
    quiet = render_speed(tmp_path, tmp_path / "quiet.wav", "quiet")
    print(f"{clip}: {quiet:.3f} m/s at -12 dB, {loud:.3f} m/s as recorded ({quiet / loud:.2f}x)")
    assert loud > 0.02 and quiet > 0.02                      # both move
    assert 1 / 1.25 < quiet / loud < 1.25, f"speed {quiet:.3f} m/s at -12 dB vs {loud:.3f} m/s as recorded"
