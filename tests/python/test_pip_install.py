"""`pip install .` into a fresh virtual environment gives a package that works with no build tree
and no ../shared: from a folder outside the repo, the shipped model renders the bundled speech,
its BVH is the CLI's byte for byte, and the wheel's own `motus` command runs a batch."""
import os
import pathlib
import subprocess
import sys

from motus_pkg import MOTUS, ROOT, SPEECH


def test_pip_install_in_a_fresh_venv(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MOTUS_", "PYTHON", "VIRTUAL_ENV"))}
    env["PATH"] = f"{venv / 'bin'}:{env.get('PATH', '')}"
    r = subprocess.run([str(py), "-m", "pip", "install", "--disable-pip-version-check", "-q", str(ROOT)],
                       capture_output=True, text=True, timeout=3000, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]

    away = tmp_path / "elsewhere"
    away.mkdir()
    bvh = away / "py.bvh"
    code = ("import motus; m = motus.Model(); x = m.render(%r); print(x.rotations.shape); x.to_bvh(%r); "
            "print(motus.__file__)" % (str(SPEECH), str(bvh)))
    r = subprocess.run([str(py), "-c", code], capture_output=True, text=True, timeout=600, cwd=away, env=env)
    assert r.returncode == 0, r.stderr
    shape, where = r.stdout.strip().splitlines()
    assert shape == "(540, 52, 4)"
    assert str(venv) in where and str(ROOT) not in where  # the installed package, not the source tree

    ref = away / "cli.bvh"
    subprocess.run([str(MOTUS), "render", "--audio", str(SPEECH), "--out-bvh", str(ref)], check=True,
                   capture_output=True, timeout=600)
    assert bvh.read_bytes() == ref.read_bytes()

    # The wheel's CLI finds the wheel's model, from anywhere.
    (away / "m.csv").write_text(f"audio,id\n{SPEECH},one\n")
    r = subprocess.run(["motus", "batch", "m.csv", "--out", "out"], capture_output=True, text=True, timeout=600,
                       cwd=away, env=env)
    assert r.returncode == 0, r.stderr
    assert (away / "out" / "one.bvh").read_bytes() == ref.read_bytes()
    typed = pathlib.Path(where).parent / "py.typed"
    assert typed.exists()
