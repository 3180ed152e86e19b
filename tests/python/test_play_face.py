"""`motus play` gives the avatar a face: on a motion that never moves, the only pixels that
change are the face's. Without --audio only the eyes move (blinks, saccades: docs/face.md); with
it the lips follow the speech too, below the eyes, on many frames. Frames are decoded with the
ffmpeg program (installed by the test set-up)."""
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = str(BUILD / "bin" / "motus")
SPEECH = str(ROOT / "assets/samples/beat2_scott_excerpt.wav")

pytestmark = pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="no ffmpeg program")


def still_bvh(tmp_path, frames=240):
    """A canonical BVH (motus's own layout) holding the rest pose for `frames` frames."""
    src = tmp_path / "src.bvh"
    r = subprocess.run([MOTUS, "convert", str(ROOT / "tests/data/motion/cmu_131_01_60f.bvh"), str(src)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = src.read_text()
    head, motion = text.split("MOTION\n", 1)
    first = motion.splitlines()[2].split()
    row = " ".join(first[:3] + ["0"] * (len(first) - 3))
    out = tmp_path / "still.bvh"
    out.write_text(head + f"MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n" + "\n".join([row] * frames) + "\n")
    return out


def frames_of(tmp_path, name, bvh, *extra):
    d = tmp_path / name
    r = subprocess.run([MOTUS, "play", str(bvh), "--frames-dir", str(d), "--size", "320x180", "--camera", "upper", *extra],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    raw = subprocess.run(["ffmpeg", "-loglevel", "error", "-i", str(d / "frame_%06d.png"), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, 180, 320, 3).astype(np.int16)


def changed_frames(v):
    """Frames that differ from the first anywhere, and the rows where any frame differs."""
    d = np.abs(v - v[0]).sum(axis=3) > 40
    per_frame = d.reshape(len(v), -1).sum(axis=1)
    rows = np.nonzero(d.any(axis=(0, 2)))[0]
    return int((per_frame > 3).sum()), rows


def test_play_face_talks_with_the_speech_and_blinks_without(tmp_path):
    bvh = still_bvh(tmp_path)
    talking = frames_of(tmp_path, "talk", bvh, "--audio", SPEECH)
    quiet = frames_of(tmp_path, "quiet", bvh)
    n_talk, rows_talk = changed_frames(talking)
    n_quiet, rows_quiet = changed_frames(quiet)
    assert len(talking) == len(quiet) == 240
    # Silent, the eyes alone move (blinks, saccades): some frames change, in a few rows.
    assert n_quiet > 0, "the eyes never moved in 8 s"
    eyes_bottom = rows_quiet.max()
    # 8 s (the speech is 18 s): the mouth, below the eyes, opens on many frames.
    d = np.abs(talking - talking[0]).sum(axis=3) > 40
    mouth_frames = int((d[:, eyes_bottom + 2:, :].reshape(len(talking), -1).sum(axis=1) > 3).sum())
    print(f"play: eyes move on {n_quiet} silent frames (rows to {eyes_bottom}); the mouth below them on {mouth_frames} talking frames")
    assert mouth_frames > 40, (mouth_frames, eyes_bottom)
    assert n_talk >= mouth_frames
    # The body never moves: what changes is in the upper part of the shot (the head).
    assert rows_talk.max() < 180 * 0.5, rows_talk.max()
    assert rows_quiet.max() < 180 * 0.5, rows_quiet.max()
