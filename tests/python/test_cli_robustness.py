"""Every option, output path and input file is checked before the model or the audio work
starts: one line on stderr naming the option or file, the documented exit code (1 bad input,
2 usage), and no log line from the run itself (so the check came first). Also the commands a
newcomer types first (--version, help, typos) and the default model found from any folder."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MODEL = pathlib.Path(os.environ.get("MOTUS_TEST_MODEL", ROOT / "assets/models/default.safetensors"))

MOTUS = str(BUILD / "bin" / "motus")
SPEECH = str(ROOT / "assets/samples/beat2_scott_excerpt.wav")
BVH_IN = str(ROOT / "tests/data/motion/cmu_131_01_60f.bvh")


def run(*args, cwd=ROOT, env=None, timeout=120, stdin=None):
    return subprocess.run([MOTUS, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env,
                          stdin=stdin)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("robust")
    png = d / "face.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    (d / "a_folder").mkdir()
    (d / "plain_file").write_text("x")
    (d / "keys.json").write_text("{ not json")
    return d


LIVE = ["live", "--audio", SPEECH, "--realtime"]

# (arguments, exit code, what the one line must name). {d} is the module's scratch folder.
CASES = [
    (["render", "--audio", SPEECH], 2, "nothing to write"),
    (["play", BVH_IN], 2, "nothing to write"),
    (["render", "--audio", SPEECH, "--out-bvh", "/nonexistent/x.bvh"], 1, "/nonexistent"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/a_folder"], 1, "is a folder"),
    (["render", "--audio", "{d}/missing.wav", "--out-bvh", "{d}/x.bvh"], 1, "missing.wav"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/x.bvh", "--steps", "-3"], 1, "--steps"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/x.bvh", "--steps", "0"], 1, "--steps"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/x.bvh", "--guidance", "100"], 1, "--guidance"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/x.bvh", "--threads", "-2"], 1, "--threads"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/x.bvh", "--smooth", "20"], 1, "--smooth"),
    (["render", "--audio", SPEECH, "--out-bvh", "{d}/x.bvh", "--model", "{d}/none.safetensors"], 1, "none.safetensors"),
    (["render", "--audio", SPEECH, "--out-video", "{d}/x.mp4", "--avatar", "{d}/face.png"], 1, "PNG"),
    (["render", "--audio", SPEECH, "--out-video", "{d}/x.mp4", "--avatar", "{d}/nope.vrm"], 1, "nope.vrm"),
    (["render", "--audio", SPEECH, "--out-video", "{d}/x.mp4", "--size", "1281x720"], 1, "even"),
    (["render", "--audio", SPEECH, "--out-video", "{d}/x.mp4", "--size", "huge"], 1, "--size"),
    (["render", "--audio", SPEECH, "--out-video", "{d}/x.mp4", "--msaa", "64"], 1, "--msaa"),
    (["render", "--audio", SPEECH, "--out-video", "/nonexistent/x.mp4"], 1, "/nonexistent"),
    (["render", "--audio", SPEECH, "--frames-dir", "{d}/plain_file"], 1, "not a folder"),
    (["play", BVH_IN, "--out-video", "{d}/x.mp4", "--fps", "0"], 1, "--fps"),
    (["play", BVH_IN, "--out-video", "{d}/x.mp4", "--audio", "{d}/missing.wav"], 1, "missing.wav"),
    (LIVE + ["--stats-json", "/nonexistent/s.json"], 1, "--stats-json"),
    (LIVE + ["--out-bvh", "{d}/a_folder"], 1, "--out-bvh"),
    (["live", "--audio", SPEECH], 2, "--realtime"),
    (["live", "--audio", SPEECH, "--realtime", "--stdin", "16000"], 2, "exactly one"),
    (["live", "--stdin", "5"], 1, "--stdin"),
    (LIVE + ["--live-window", "5"], 1, "live windowing"),
    (LIVE + ["--playout-delay", "-1"], 1, "--playout-delay"),
    (LIVE + ["--vmc", "127.0.0.1:0"], 1, "127.0.0.1:0"),
    (LIVE + ["--vmc", "no-such-host.invalid:39539"], 1, "no-such-host.invalid"),
    (LIVE + ["--hotkeys", "{d}/missing.json"], 1, "missing.json"),
    (LIVE + ["--hotkeys", "{d}/keys.json"], 1, "keys.json"),
    (LIVE + ["--avatar", "{d}/face.png"], 1, "PNG"),
    (LIVE + ["--render-offscreen", "10x10"], 1, "--render-offscreen"),
    (LIVE + ["--steps", "5000"], 1, "--steps"),
    (LIVE + ["--guidance", "-4"], 1, "--guidance"),
    (["features", "--audio", SPEECH, "--out", "/nonexistent/f.npy"], 1, "/nonexistent"),
    (["convert", BVH_IN, "/nonexistent/out.bvh"], 1, "/nonexistent"),
    (["eval", "--model", str(ROOT / "assets/models/default.safetensors"), "--audio", SPEECH, "--reference", BVH_IN,
      "--reference-format", "bvh", "--json", "/nonexistent/e.json"], 1, "--json"),
]


@pytest.mark.parametrize("args,code,names", CASES, ids=[" ".join(c[0][:1] + c[0][-2:]) for c in CASES])
def test_bad_option_fails_first_with_one_line(files, args, code, names):
    r = run(*[a.replace("{d}", str(files)) for a in args])
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert r.returncode == code, r.stderr
    assert len(lines) == 1, r.stderr          # one line, and no log line of a run that started
    assert "error" in lines[0] and names in lines[0], lines[0]
    assert r.stdout == ""


def test_version_help_and_typos():
    v = run("--version")
    assert v.returncode == 0 and v.stdout.startswith("motus ") and v.stdout == run("version").stdout
    h = run("help")
    assert h.returncode == 0 and "render" in h.stdout and "live" in h.stdout
    hr = run("help", "render")
    assert hr.returncode == 0 and "--out-bvh" in hr.stdout
    assert run("help", "nosuch").returncode == 2
    typo = run("rendr", "--audio", SPEECH)
    assert typo.returncode == 2 and "did you mean 'render'" in typo.stderr
    far = run("zzzzzzzz")
    assert far.returncode == 2 and "unknown command" in far.stderr and "did you mean" not in far.stderr
    bare = run()
    assert bare.returncode == 2 and "render" in bare.stderr


def test_default_model_is_found_from_any_folder(tmp_path):
    # No --model, run from a folder that has no assets/: the model next to the executable.
    out = tmp_path / "x.bvh"
    r = run("render", "--audio", SPEECH, "--out-bvh", str(out), "--steps", "2", cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0
    # $MOTUS_MODEL overrides it, and a wrong one is named.
    env = dict(os.environ, MOTUS_MODEL=str(tmp_path / "gone.safetensors"))
    r = run("render", "--audio", SPEECH, "--out-bvh", str(out), cwd=tmp_path, env=env)
    assert r.returncode == 1 and "gone.safetensors" in r.stderr and "MOTUS_MODEL" in r.stderr


def test_stdin_from_a_file_is_paced_not_dropped(tmp_path):
    # A raw file redirected into `live --stdin` arrives all at once; it is replayed in real time
    # instead of overrunning the input ring (which would drop most of it).
    raw = tmp_path / "speech.raw"
    import numpy as np
    import soundfile as sf
    audio, rate = sf.read(SPEECH, dtype="int16")
    assert rate == 16000
    raw.write_bytes(audio[: rate * 2].tobytes())  # 2 s
    stats = tmp_path / "s.json"
    with open(raw, "rb") as f:
        r = run("live", "--stdin", "16000", "--stats-json", str(stats), "--steps", "2", stdin=f, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "replaying it in real time" in r.stderr
    import json
    s = json.loads(stats.read_text())
    assert s["audio"]["dropped"] == 0
    assert abs(s["frames"] - 60) <= 1
