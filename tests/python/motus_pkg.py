"""Shared by the tests of the `motus` Python package: imports it from the source tree (the build's
compiled module), and cuts the bundled speech into short clips for batch tests."""
import os
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
SPEECH = ROOT / "assets/samples/beat2_scott_excerpt.wav"
MOTUS = BUILD / "bin" / "motus"
os.environ.setdefault("MOTUS_BUILD", str(BUILD))
if str(ROOT / "apps/python") not in sys.path:
    sys.path.insert(0, str(ROOT / "apps/python"))

import motus  # noqa: E402


def cut_clips(folder: pathlib.Path, n: int, seconds: float = 2.0) -> list[pathlib.Path]:
    """n clips of `seconds` each from the bundled speech (wrapping around), as 16 kHz WAVs."""
    import numpy as np
    import soundfile as sf
    pcm, rate = sf.read(str(SPEECH), dtype="float32")
    step = int(seconds * rate)
    paths = []
    for i in range(n):
        start = (i * step) % max(1, len(pcm) - step)
        p = folder / f"clip{i:02d}.wav"
        sf.write(str(p), pcm[start:start + step], rate)
        paths.append(p)
    return paths
