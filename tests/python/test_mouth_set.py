"""Lips that close and eyes that look, end to end through the CLI. espeak-ng's "pa" and "ma"
trains (mouth_set.py): offline `motus render --out-face` closes the mouth below 0.1 for at least
8 of every 10 consonants and opens it above 0.5 on the syllables, and a second's pause rests it
below 0.05; live, a VMC receiver on loopback sees the same from `motus live --realtime`, with the
lips' capture -> Blend sent latency under 90 ms in --stats-json. On real speech the eyes move
(the Look* blends and eye bones change on at least a fifth of the frames) and the blinks come
8-30 a minute, none in the loudest tenth of the frames."""
import csv
import json
import os
import pathlib
import socket
import subprocess

import numpy as np
import pytest
import soundfile as sf
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

import mouth_set as M

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = str(BUILD / "bin" / "motus")
SPEECH = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"
SHIPPED = ROOT / "assets" / "models" / "default.safetensors"
TINY = ROOT / "tests" / "data" / "stream_tiny_random.safetensors"
VOWELS = ("A", "I", "U", "E", "O")

needs_espeak = pytest.mark.skipif(not M.have_espeak(), reason="espeak-ng not installed (make test installs it)")


def model():
    return SHIPPED if SHIPPED.exists() else TINY


def render_face(tmp_path, wav):
    out = tmp_path / (wav.stem + ".csv")
    r = subprocess.run([MOTUS, "render", "--audio", str(wav), "--out-face", str(out), "--model", str(model()), "--steps", "2"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = list(csv.DictReader(open(out)))
    assert rows and list(rows[0])[:6] == ["time", *VOWELS], list(rows[0])
    return rows


def trains(tmp_path):
    """The pa train, a second of silence, the ma train: (wav, samples, where the pause starts)."""
    pa = M.espeak(M.train("p", 10), tmp_path / "pa.wav")
    ma = M.espeak(M.train("m", 10), tmp_path / "ma.wav")
    pcm = np.concatenate([pa, np.zeros(M.RATE, np.float32), ma])
    wav = tmp_path / "pa_ma.wav"
    sf.write(str(wav), pcm, M.RATE, subtype="PCM_16")
    return wav, pa, ma


@needs_espeak
def test_render_closes_the_lips_on_pa_and_ma(tmp_path):
    wav, pa, ma = trains(tmp_path)
    rows = render_face(tmp_path, wav)
    largest = np.array([max(float(r[v]) for v in VOWELS) for r in rows])
    total = np.array([sum(float(r[v]) for v in VOWELS) for r in rows])
    n_pa = len(pa) * 30 // M.RATE
    for name, pcm, first in (("pa", pa, 0), ("ma", ma, (len(pa) + M.RATE) * 30 // M.RATE)):
        n, opened, closures, closed, lows = M.score_frames(pcm, largest[first:])
        print(f"render {name}: {n} syllables, {opened} open > 0.5, {closed} of {closures} closures < 0.1: {np.round(lows, 2)}")
        assert n == 10, f"{name}: the sound should have ten vowels"
        assert opened >= 9, (name, opened)
        assert closed * 10 >= closures * 8, (name, lows)
    pause = total[n_pa + 5: (len(pa) + M.RATE) * 30 // M.RATE - 1]
    print(f"render pause: most open {pause.max():.3f} over {len(pause)} frames")
    assert len(pause) >= 20 and pause.max() < 0.05
    # At most two vowels at once, the second capped at half the first.
    v = np.array([[float(r[x]) for x in VOWELS] for r in rows])
    assert ((v > 1e-4).sum(axis=1) <= 2).all()
    s = np.sort(v, axis=1)
    assert (s[:, -2] <= 0.5 * s[:, -1] + 1e-3).all()


def receive_live(tmp_path, wav, *extra):
    """motus live --realtime into a loopback receiver: per frame, {blend: value} and {bone: rotation}."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.2)
    stats = tmp_path / "stats.json"
    cmd = [MOTUS, "live", "--audio", str(wav), "--realtime", "--vmc", f"127.0.0.1:{rx.getsockname()[1]}", "--model", str(model()),
           "--threads", "2", "--stats-json", str(stats), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    frames, blends, bones, applied = [], {}, {}, None
    try:
        while True:
            try:
                packet, _ = rx.recvfrom(65536)
            except socket.timeout:
                if proc.poll() is not None:
                    break
                continue
            stack = [OscBundle(packet)] if OscBundle.dgram_is_bundle(packet) else [[OscMessage(packet)]]
            while stack:
                for m in stack.pop():
                    if isinstance(m, OscBundle):
                        stack.append(m)
                    elif m.address == "/VMC/Ext/Blend/Val":
                        blends[m.params[0]] = m.params[1]
                    elif m.address == "/VMC/Ext/Blend/Apply":
                        applied = dict(blends)  # receivers apply the values only here
                    elif m.address == "/VMC/Ext/Bone/Pos" and m.params[0] in ("LeftEye", "RightEye"):
                        bones[m.params[0]] = np.array(m.params[4:8])
                    elif m.address == "/VMC/Ext/T":
                        frames.append((applied, dict(bones)))
                        blends, bones, applied = {}, {}, None
        log = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
        rx.close()
    assert proc.returncode == 0, log
    assert frames and all(b is not None for b, _ in frames), "a frame without Blend/Apply"
    return frames, json.loads(stats.read_text()), log


@needs_espeak
def test_live_vmc_closes_the_lips_on_pa_and_ma_in_time(tmp_path):
    wav, _, _ = trains(tmp_path)
    frames, stats, log = receive_live(tmp_path, wav)
    largest = [max(b[v] for v in VOWELS) for b, _ in frames]
    total = np.array([sum(b[v] for v in VOWELS) for b, _ in frames])
    runs, closures, closed, lows = M.score_sequence(largest)
    print(f"live: {runs} open runs, {closed} of {closures} closures < 0.1: {np.round(lows, 2)}")
    assert runs >= 19, f"20 syllables should open the mouth 20 times, saw {runs}"
    assert closed * 10 >= closures * 8, lows
    # The pause: the longest stretch of a resting mouth holds most of the second.
    rest = longest = 0
    for t in total:
        rest = rest + 1 if t < 0.05 else 0
        longest = max(longest, rest)
    assert longest >= 20, f"the mouth rested {longest} frames at most"
    mouth = stats["mouth_sent_latency_ms"]
    print(f"live: mouth capture -> Blend sent p50 {mouth['p50']:.1f} / p95 {mouth['p95']:.1f} ms")
    assert 0 < mouth["p95"] <= 90.0, mouth


def loudest_tenth(pcm, frames):
    rms = np.array([np.sqrt(np.mean(pcm[max(0, int((f / 30 - 1 / 60) * M.RATE)):int((f / 30 + 1 / 60) * M.RATE)] ** 2) + 1e-12)
                    for f in range(frames)])
    return rms >= np.quantile(rms, 0.9)


def test_render_eyes_and_blinks_on_real_speech(tmp_path):
    rows = render_face(tmp_path, SPEECH)
    a, rate = sf.read(str(SPEECH), dtype="float32")
    pcm = M.resample(a if a.ndim == 1 else a.mean(axis=1), rate)
    yaw = np.array([float(r["gaze_yaw"]) for r in rows])
    pitch = np.array([float(r["gaze_pitch"]) for r in rows])
    look = np.array([[float(r[k]) for k in ("LookUp", "LookDown", "LookLeft", "LookRight")] for r in rows])
    moved = np.mean((np.abs(np.diff(look, axis=0)) > 1e-3).any(axis=1))
    print(f"render: Look* change on {moved * 100:.0f} % of frames; yaw {yaw.min():.1f}..{yaw.max():.1f}, pitch {pitch.min():.1f}..{pitch.max():.1f}")
    assert moved >= 0.2
    assert np.abs(yaw).max() <= 30 and np.abs(pitch).max() <= 20
    blink = np.array([float(r["Blink"]) for r in rows])
    starts = np.count_nonzero((blink[1:] > 0.5) & (blink[:-1] <= 0.5))
    per_minute = starts / (len(rows) / 30) * 60
    loud = loudest_tenth(pcm, len(rows))
    print(f"render: {starts} blinks in {len(rows) / 30:.1f} s ({per_minute:.1f} a minute), {np.sum((blink > 0) & loud)} in the loudest tenth")
    assert 8 <= per_minute <= 30
    assert not np.any((blink > 0) & loud)


def test_live_vmc_eyes_move(tmp_path):
    a, rate = sf.read(str(SPEECH), dtype="float32")
    wav = tmp_path / "speech6s.wav"
    sf.write(str(wav), a[: int(rate * 6)], rate, subtype="PCM_16")
    frames, _, _ = receive_live(tmp_path, wav)
    look = np.array([[b["LookUp"], b["LookDown"], b["LookLeft"], b["LookRight"]] for b, _ in frames])
    eyes = np.array([np.concatenate([e["LeftEye"], e["RightEye"]]) for _, e in frames])
    blends_moved = np.mean((np.abs(np.diff(look, axis=0)) > 1e-3).any(axis=1))
    bones_moved = np.mean((np.abs(np.diff(eyes, axis=0)) > 1e-5).any(axis=1))
    print(f"live: Look* blends change on {blends_moved * 100:.0f} %, eye bones on {bones_moved * 100:.0f} % of {len(frames)} frames")
    assert blends_moved >= 0.2 and bones_moved >= 0.2
    assert np.allclose(np.linalg.norm(eyes[:, :4], axis=1), 1, atol=1e-4)
