"""Shared by the tests that judge the shipped model through the engine: render speech to a BVH
with the model under test (MOTUS_TEST_MODEL, default the shipped file) and read it back as the
motion representation."""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MODEL = pathlib.Path(os.environ.get("MOTUS_TEST_MODEL", ROOT / "assets/models/default.safetensors"))
sys.path.insert(0, str(ROOT / "training"))


@pytest.fixture
def render_rep(tmp_path):
    """render_rep(audio, *options) -> (T, D) representation of what `motus render` wrote."""
    from motus_train import eval as E
    count = [0]

    def render(audio, *options):
        count[0] += 1
        out = tmp_path / f"render_{count[0]}.bvh"
        r = subprocess.run([str(BUILD / "bin" / "motus"), "render", "--model", str(MODEL), "--audio", str(audio),
                            "--out-bvh", str(out), "--steps", "10", *options],
                           capture_output=True, text=True, timeout=600, cwd=ROOT)
        assert r.returncode == 0, r.stderr[-2000:]
        return E.read_reference(str(out), "bvh")
    return render
