"""`cmake --install` into a fresh prefix gives what an app maker needs: the library, motus.h and
a pkg-config file. A C host compiled with `pkg-config --cflags --libs motus` against that prefix
(not the build tree) loads the installed model through the 0.3 API and gets poses."""
import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))

HOST = r"""
#include <stdio.h>
#include <motus.h>
int main(int argc, char** argv) {
  motus_model* m = NULL;
  if (motus_model_load(argv[1], &m) != MOTUS_OK) { fprintf(stderr, "%s\n", motus_last_error(NULL)); return 2; }
  motus_params p = motus_default_params();
  p.mode = MOTUS_MODE_OFFLINE;
  p.sampler_steps = 2;
  motus_stream* s = NULL;
  if (motus_stream_create(m, &p, &s) != MOTUS_OK) { fprintf(stderr, "%s\n", motus_last_error(NULL)); return 3; }
  motus_model_free(m);
  static float pcm[16000];
  for (int i = 0; i < 16000; ++i) pcm[i] = (i % 160 < 80 ? 0.1f : -0.1f);
  if (motus_stream_feed_audio(s, pcm, 16000, 16000) != MOTUS_OK || motus_stream_finish(s) != MOTUS_OK) return 4;
  motus_pose pose;
  int n = 0;
  while (motus_stream_poll_pose(s, -1.0, &pose) == MOTUS_OK) ++n;
  motus_stream_free(s);
  printf("poses %d version %d.%d\n", n, MOTUS_VERSION_MAJOR, MOTUS_VERSION_MINOR);
  return n == 30 ? 0 : 5;
}
"""


def test_installed_prefix_builds_and_runs_a_c_host(tmp_path):
    if not shutil.which("pkg-config") or not shutil.which("cc"):
        pytest.skip("pkg-config or cc missing")
    prefix = tmp_path / "prefix"
    r = subprocess.run(["cmake", "--install", str(BUILD), "--prefix", str(prefix)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    pcdirs = list(prefix.glob("lib*/pkgconfig")) + list(prefix.glob("lib/*/pkgconfig"))
    assert pcdirs and (pcdirs[0] / "motus.pc").exists()
    env = dict(os.environ, PKG_CONFIG_PATH=str(pcdirs[0]))
    flags = subprocess.run(["pkg-config", "--cflags", "--libs", "motus"], capture_output=True, text=True, env=env)
    assert flags.returncode == 0, flags.stderr
    assert str(prefix) in flags.stdout and "-lmotus" in flags.stdout
    src = tmp_path / "host.c"
    src.write_text(HOST)
    exe = tmp_path / "host"
    r = subprocess.run(["cc", str(src), "-o", str(exe), *flags.stdout.split()], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    libdir = next(p for p in flags.stdout.split() if p.startswith("-L"))[2:]
    model = prefix / "share" / "motus" / "models" / "default.safetensors"
    assert model.exists()
    r = subprocess.run([str(exe), str(model)], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, LD_LIBRARY_PATH=libdir))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("poses 30 version 0.5")
