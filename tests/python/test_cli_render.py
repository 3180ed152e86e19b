"""`motus render` video options (shared with `motus play`): size, background, multisampling, and a
bad value failing before the model runs."""
import os
import pathlib
import subprocess

import struct
import zlib

import numpy as np
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
SPEECH = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"


def read_png_rgba(path):
    """8-bit RGBA, non-interlaced PNG -> (H, W, 4) uint8 (all five row filters)."""
    data = pathlib.Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, hdr = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            hdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, color, _, _, interlace = hdr
    assert depth == 8 and color == 6 and interlace == 0, hdr
    raw, stride, bpp = zlib.decompress(idat), w * 4, 4
    out = np.zeros((h, stride), np.int32)
    prev = np.zeros(stride, np.int32)
    for y in range(h):
        f, row = raw[y * (stride + 1)], np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        cur = np.zeros(stride, np.int32)
        for x in range(stride):
            a = cur[x - bpp] if x >= bpp else 0
            b, c = prev[x], (prev[x - bpp] if x >= bpp else 0)
            pred = {0: 0, 1: a, 2: b, 3: (a + b) // 2}.get(f)
            if pred is None:
                p_ = a + b - c
                pa, pb, pc = abs(p_ - a), abs(p_ - b), abs(p_ - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (row[x] + pred) & 255
        out[y], prev = cur, cur
    return out.reshape(h, w, 4).astype(np.uint8)


def two_seconds(tmp_path):
    a, sr = sf.read(SPEECH, dtype="float32")
    out = tmp_path / "speech.wav"
    sf.write(out, a[: 2 * sr], sr)
    return out


def test_render_frames_with_transparent_background(tmp_path):
    frames = tmp_path / "frames"
    r = subprocess.run([str(MOTUS), "render", "--audio", str(two_seconds(tmp_path)), "--frames-dir", str(frames),
                        "--size", "160x120", "--msaa", "1", "--background", "transparent", "--steps", "4"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    pngs = sorted(frames.glob("*.png"))
    assert len(pngs) == 60
    img = read_png_rgba(pngs[30])
    assert img.shape == (120, 160, 4)
    assert img[0, 0, 3] == 0                      # the background is see-through
    assert (img[..., 3] == 255).sum() > 200       # the avatar is not


def test_render_bad_background_fails_before_the_model(tmp_path):
    frames = tmp_path / "frames"
    r = subprocess.run([str(MOTUS), "render", "--audio", str(two_seconds(tmp_path)), "--frames-dir", str(frames),
                        "--background", "#zz"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "--background" in lines[0] and "#zz" in lines[0]
    assert not frames.exists() or not any(frames.iterdir())
