"""The PyTorch parity tests (test_engine_parity.py) once per kernel path of the engine, each
forced with MOTUS_ISA in its own process (the path is chosen once per process): generic
(OpenBLAS, itself capped to a core without AVX), avx2 (AVX2 + FMA) and avx512. A path this CPU
cannot run is skipped, by name."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def _env(isa):
    env = dict(os.environ, MOTUS_ISA=isa, PYTHONPATH=str(REPO / "training"))
    if isa == "generic":
        env["OPENBLAS_CORETYPE"] = "Nehalem"   # OpenBLAS picks its kernels at load, apart from MOTUS_ISA
    return env


@pytest.mark.parametrize("isa", ["generic", "avx2", "avx512"])
def test_parity_on_every_kernel_path(isa):
    probe = subprocess.run([sys.executable, "-c", "from motus_train.native import load_native; "
                            "print(load_native('engine').kernel_isa())"],
                           env=_env(isa), capture_output=True, text=True, timeout=120)
    assert probe.returncode == 0, probe.stderr
    if probe.stdout.strip() != isa:
        pytest.skip(f"kernel path {isa} not available on this CPU (it runs {probe.stdout.strip()})")
    # Forward and sampling parity, thread independence and the inpainting clamp: the tests that
    # exercise the kernels (the file-format tests do not depend on the path).
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(HERE / "test_engine_parity.py"),
                        "-k", "forward or sampling or detail or prediction or guidance or thread or inpainting"],
                       env=_env(isa), capture_output=True, text=True, timeout=1200, cwd=REPO)
    assert r.returncode == 0, f"MOTUS_ISA={isa}\n" + r.stdout[-3000:] + r.stderr[-2000:]
    assert " passed" in r.stdout
