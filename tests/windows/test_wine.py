"""The Windows build under Wine (Debian wine64), against the Linux build beside it:
- `motus.exe render` of the bundled speech writes the BVH the Linux build writes, within 0.1
  degrees on every bone of every frame (the model found from the exe, as on Linux);
- `motus.exe live --audio F --realtime --vmc 127.0.0.1:P` reaches a receiver on the Linux side of
  loopback with every frame, Blend/Apply included (tests/python/test_vmc.py's checks, also with
  --avatar: retargeting through Ceres, and with --hotkeys: hidapi);
- a C host .exe linked against motus.dll feeds speech with a NaN and polls poses, and lives
  (tests/vtuber/plugin_c_robustness.c, cross-compiled);
- bad input gives one line and exit code 1; `motus.exe devices` runs and says what it found;
- PNG frames come from the hidden-window (WGL) back end, and `live --window` opens its window,
  under a virtual X server.
`make test` runs `make windows` first; a missing build is a failure, not a skip."""
import math
import re
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import wine  # noqa: E402

ROOT = wine.ROOT
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
SPEECH = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"
MINGW_CC = "x86_64-w64-mingw32-gcc-posix"


@pytest.fixture(scope="module", autouse=True)
def dist():
    wine.require_dist()
    # The first start in a new Wine prefix creates it and says so on stderr: done here, so the
    # tests that count output lines see only motus's.
    r = wine.run(wine.MOTUS_EXE, "version", timeout=300)
    assert r.returncode == 0 and r.stdout.startswith("motus "), r.stdout + r.stderr


def read_bvh(path):
    """(joint names with their channel lists, frames x channels array) of a BVH file."""
    joints, data, in_motion = [], [], False
    for line in pathlib.Path(path).read_text().splitlines():
        w = line.split()
        if not w:
            continue
        if in_motion:
            if w[0] not in ("Frames:", "Frame"):
                data.append([float(v) for v in w])
        elif w[0] in ("ROOT", "JOINT"):
            joints.append([w[1], []])
        elif w[0] == "CHANNELS":
            joints[-1][1] = w[2:]
        elif w[0] == "MOTION":
            in_motion = True
    return joints, np.array(data)


def rotation(channels, values):
    """The rotation matrix of one joint's Euler channels (degrees, applied in the listed order)."""
    r = np.eye(3)
    for c, v in zip(channels, values):
        if not c.endswith("rotation"):
            continue
        a = math.radians(v)
        ca, sa = math.cos(a), math.sin(a)
        m = {"X": [[1, 0, 0], [0, ca, -sa], [0, sa, ca]],
             "Y": [[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]],
             "Z": [[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]}[c[0]]
        r = r @ np.array(m)
    return r


def bone_angles(joints, a, b):
    """Per frame and joint, the angle in degrees between the two files' rotations."""
    out = np.zeros((len(a), len(joints)))
    for f in range(len(a)):
        col = 0
        for j, (_, ch) in enumerate(joints):
            ra, rb = rotation(ch, a[f, col:col + len(ch)]), rotation(ch, b[f, col:col + len(ch)])
            cos = (np.trace(ra.T @ rb) - 1) / 2
            out[f, j] = math.degrees(math.acos(min(1.0, max(-1.0, cos))))
            col += len(ch)
    return out


# Every kernel path (MOTUS_ISA caps the runtime dispatch; "" = what cpuid picks), with the
# default thread count: the portable path runs OpenBLAS from all worker threads at once.
@pytest.mark.parametrize("isa", ["", "avx2", "generic"])
def test_render_bvh_matches_linux(tmp_path, isa):
    linux, windows = tmp_path / "linux.bvh", tmp_path / "windows.bvh"
    isa_env = {"MOTUS_ISA": isa} if isa else {}
    r = subprocess.run([str(BUILD / "bin" / "motus"), "render", "--audio", str(SPEECH), "--out-bvh", str(linux)],
                       capture_output=True, text=True, timeout=900, cwd=ROOT, env={**os.environ, **isa_env})
    assert r.returncode == 0, r.stderr[-2000:]
    # As a user has it: the zip unpacked elsewhere, and no --model: motus.exe finds
    # share/motus/models/default.safetensors beside itself (not the repository's assets/).
    import zipfile
    zipfile.ZipFile(wine.DIST.parent / "motus-windows-x64.zip").extractall(tmp_path / "unzipped")
    exe = tmp_path / "unzipped" / "motus-windows-x64" / "motus.exe"
    ja, a = read_bvh(linux)
    # The portable path thrice: a BLAS that is not safe from several threads differs by chance.
    for _ in range(3 if isa == "generic" else 1):
        r = wine.run(exe, "render", "--audio", SPEECH, "--out-bvh", windows, cwd=tmp_path, extra_env=isa_env)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        check_same_motion(ja, a, windows)


def check_same_motion(ja, a, windows):
    jb, b = read_bvh(windows)
    assert ja == jb and len(ja) > 20
    assert a.shape == b.shape and a.shape[0] >= 30 * 17, (a.shape, b.shape)   # 18 s of speech at 30 fps
    angles = bone_angles(ja, a, b)
    worst = np.unravel_index(np.argmax(angles), angles.shape)
    assert angles.max() < 0.1, f"{ja[worst[1]][0]} differs by {angles.max():.4f} deg at frame {worst[0]}"
    # The root's position channels too (metres in the file's units), and the motion is not still.
    assert np.abs(a[:, :3] - b[:, :3]).max() < 1e-3
    assert np.abs(a[1:] - a[:-1]).max() > 1.0


def linux_vmc_tests(tmp_path, monkeypatch):
    """tests/python/test_vmc.py, its `motus` being motus.exe under Wine."""
    sys.path.insert(0, str(ROOT / "tests" / "python"))
    import test_vmc as V
    monkeypatch.setattr(V, "MOTUS", wine.wrapper(tmp_path))
    return V


# The Linux VMC tests, run on motus.exe into the same Linux-side receiver: every frame the
# command reports arrives whole (root, bones, the blends, Apply, OK, T), also retargeted onto a
# VRM (Ceres), unbundled at a capped rate; a broken avatar file; hotkey configs (hidapi, no device).
@pytest.mark.parametrize("name", ["test_live_stream_decodes", "test_live_stream_retargets_onto_avatar",
                                  "test_unbundled_stream_at_a_lower_rate",
                                  "test_bad_avatar_is_one_line_error", "test_hotkeys_config_checked_against_the_model"])
def test_linux_vmc_checks_hold_for_motus_exe(tmp_path, monkeypatch, name):
    getattr(linux_vmc_tests(tmp_path, monkeypatch), name)(tmp_path)


def test_c_host_linked_to_the_dll_survives_a_nan(tmp_path):
    exe = tmp_path / "plugin_c_robustness.exe"
    c = subprocess.run([MINGW_CC, "-std=c11", "-O1", "-I", str(wine.DIST / "include"), "-I", str(ROOT / "tests/vtuber"),
                        str(ROOT / "tests/vtuber/plugin_c_robustness.c"), "-o", str(exe),
                        "-L", str(wine.DIST / "lib"), "-lmotus", "-lwinpthread"], capture_output=True, text=True)
    assert c.returncode == 0, c.stderr
    r = wine.run(exe, ROOT, timeout=600)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    assert "CHECK failed" not in out
    m = re.search(r"NaN/Inf/1e30 in live speech: (\d+) poses, (\d+) non-finite", out)
    assert m and int(m.group(1)) >= 30 and int(m.group(2)) > 0, out[-2000:]
    assert re.search(r"offline [\d.]+ s fed at once: \d+ poses", out), out[-2000:]


@pytest.mark.parametrize("args,needle", [
    (["render", "--audio", "/nonexistent/speech.wav", "--out-bvh", "out.bvh"], "speech.wav"),
    (["render", "--audio", "NOTWAV", "--out-bvh", "out.bvh"], "bad.wav"),
    (["render", "--audio", "SPEECH", "--model", "NOTMODEL", "--out-bvh", "out.bvh"], "bad.safetensors"),
    (["live", "--audio", "/nonexistent/speech.wav", "--realtime", "--vmc", "127.0.0.1:39539"], "speech.wav"),
    (["live", "--audio", "SPEECH", "--realtime", "--vmc", "127.0.0.1:99999"], "99999"),
])
def test_bad_input_one_line_rc1(tmp_path, args, needle):
    bad_wav = tmp_path / "bad.wav"
    bad_wav.write_bytes(b"RIFF\x10\x00\x00\x00WAVEjunkjunk")
    bad_model = tmp_path / "bad.safetensors"
    bad_model.write_bytes(b"\xff" * 64)
    args = [{"NOTWAV": bad_wav, "NOTMODEL": bad_model, "SPEECH": SPEECH}.get(a, a) for a in args]
    r = wine.run(wine.MOTUS_EXE, *args, timeout=300, cwd=tmp_path)
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert r.returncode == 1, (r.returncode, lines)
    assert len(lines) == 1 and needle in lines[0], lines


def test_devices_runs_and_says_what_it_found():
    r = wine.run(wine.MOTUS_EXE, "devices", timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "(* = default input)" in r.stdout or "no audio input devices found" in r.stdout, r.stdout


def read_png_rgba(path):
    """An 8-bit RGBA PNG as a (h, w, 4) array (what motus.exe writes; no imaging library needed)."""
    import struct
    import zlib
    data = pathlib.Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat = 8, b""
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert (depth, colour) == (8, 6), (depth, colour)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride, out = 4 * w, np.zeros((h, 4 * w), dtype=np.int64)
    for y in range(h):
        f, row = raw[y * (stride + 1)], np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int64)
        up = out[y - 1] if y else np.zeros(stride, np.int64)
        if f == 0 or f == 2:
            out[y] = (row + (up if f == 2 else 0)) % 256
        else:  # 1 sub, 3 average, 4 Paeth: each byte depends on the one 4 to its left
            cur = np.zeros(stride, np.int64)
            for x in range(stride):
                a = cur[x - 4] if x >= 4 else 0
                b, c = up[x], (up[x - 4] if x >= 4 else 0)
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[x] = (row[x] + pred) % 256
            out[y] = cur
    return out.reshape(h, w, 4)


def test_png_frames_through_the_hidden_window(tmp_path):
    frames = tmp_path / "frames"
    speech = tmp_path / "short.wav"
    import soundfile as sf
    a, rate = sf.read(str(SPEECH), dtype="float32")
    sf.write(str(speech), a[: rate], rate, subtype="PCM_16")
    r = wine.run(wine.MOTUS_EXE, "render", "--audio", speech, "--frames-dir", frames, "--size", "320x240",
                 display=True, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    pngs = sorted(frames.glob("frame_*.png"))
    assert len(pngs) >= 25
    img = read_png_rgba(pngs[len(pngs) // 2])
    assert img.shape == (240, 320, 4)
    # The avatar is drawn: the frame is opaque and not one flat colour.
    assert (img[..., 3] == 255).all()
    assert img[..., :3].reshape(-1, 3).std(axis=0).max() > 5


def test_live_window_under_a_virtual_display(tmp_path):
    # --window opens a visible GLFW window (Wine's X11 driver on Xvfb) beside the live stream.
    import soundfile as sf
    a, rate = sf.read(str(SPEECH), dtype="float32")
    speech = tmp_path / "two_seconds.wav"
    sf.write(str(speech), a[: 2 * rate], rate, subtype="PCM_16")
    r = wine.run(wine.MOTUS_EXE, "live", "--audio", speech, "--realtime", "--window", display=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-2000:]
    m = re.search(r"live: (\d+) frames", out)
    assert m and int(m.group(1)) >= 50, out[-2000:]
