"""Commands that run longer than a few seconds say how far they are and how long is left
(apps/motus/progress.h); short ones stay quiet. `--progress always|never` decides it outright,
so these tests do not depend on how fast the machine renders (a fast one finishes 83 s of
speech inside the 2 s that `auto` stays quiet)."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
LONG = ROOT.parent / "shared" / "data" / "audio" / "2_scott_0_6_6.wav"   # 83 s
SHORT = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"


@pytest.mark.skipif(not LONG.exists(), reason="../shared/data not present")
def test_a_long_render_reports_progress_with_an_estimate(tmp_path):
    r = subprocess.run([str(MOTUS), "--progress", "always", "render", "--audio", str(LONG),
                        "--out-bvh", str(tmp_path / "x.bvh")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("render: model")]
    assert lines, r.stderr
    m = re.match(r"render: model (\d+) % \(([\d.]+) of ([\d.]+) s\)(, ~(\d+) s left)?$", lines[0])
    assert m, lines[0]
    assert 0 <= int(m.group(1)) < 100 and abs(float(m.group(3)) - 83.0) < 1.0
    assert float(m.group(2)) < 83.0


@pytest.mark.skipif(not LONG.exists(), reason="../shared/data not present")
def test_progress_never_keeps_a_long_render_quiet(tmp_path):
    # a global option goes before the subcommand or after its own options alike
    r = subprocess.run([str(MOTUS), "render", "--audio", str(LONG), "--out-bvh", str(tmp_path / "x.bvh"),
                        "--progress=never"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "% (" not in r.stderr
    assert re.search(r"render: \d+ frames \(83\.\d s\)", r.stderr), r.stderr  # the summary still comes


def test_a_bad_progress_value_is_a_usage_error(tmp_path):
    r = subprocess.run([str(MOTUS), "--progress", "sometimes", "features", "--audio", str(SHORT),
                        "--out", str(tmp_path / "f.npy")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "--progress" in r.stderr
    assert not (tmp_path / "f.npy").exists()


def test_a_short_job_prints_no_progress(tmp_path):
    r = subprocess.run([str(MOTUS), "features", "--audio", str(SHORT), "--out", str(tmp_path / "f.npy")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "% (" not in r.stderr
