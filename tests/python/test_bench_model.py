"""`motus bench model` times live as `motus live` runs it: the live plan's window and hop, the
file's live steps and guidance, the live thread count; its RTF is the window's compute over the
time until the next window is due. Checked against the model file's header and against the
window count of a real `motus live` stream, so a bench that drifts from the scheduler fails."""
import json
import os
import pathlib
import subprocess

import numpy as np
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
MODEL = ROOT / "assets/models/default.safetensors"
SAMPLE = ROOT / "assets/samples/beat2_scott_excerpt.wav"


def model_config(path):
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        return json.loads(json.loads(f.read(n))["__metadata__"]["motus.config"])


def bench(tmp_path, *extra):
    out = tmp_path / "bench.json"
    r = subprocess.run([str(MOTUS), "bench", "model", "--rounds", "1", "--pairs", "1", "--frames", "60",
                        "--json", str(out), *extra], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(out.read_text()), r.stdout


def test_live_figures_follow_the_model_file_and_the_live_plan(tmp_path):
    cfg = model_config(MODEL)
    j, text = bench(tmp_path)
    live = j["live"]
    assert live["steps"] == cfg["live_steps"]
    want_guidance = cfg.get("live_guidance", -1.0)
    if want_guidance < 0:
        want_guidance = cfg["guidance"]
    assert abs(live["guidance"] - want_guidance) < 1e-6
    assert j["steps"] == cfg["offline_steps"] and abs(j["guidance"] - cfg["guidance"]) < 1e-6
    assert live["threads"] == 1
    assert live["frames"] == 32 and live["hop"] == 2   # window_plan.h's LivePlan
    assert abs(live["budget_ms"] - 1e3 * live["hop"] / cfg.get("fps", 30)) < 1e-6
    assert abs(live["ms_per_window"] - live["ms_per_step"] * live["steps"]) < 1e-6 * live["ms_per_window"] + 1e-9
    assert abs(live["rtf"] - live["ms_per_window"] / live["budget_ms"]) < 1e-9 + 1e-9 * live["rtf"]
    assert "a window every 2 frames" in text


def test_live_options_change_what_is_timed(tmp_path):
    j, _ = bench(tmp_path, "--live-frames", "48", "--live-hop", "8", "--live-steps", "3", "--live-guidance", "1",
                 "--live-threads", "2")
    live = j["live"]
    assert (live["frames"], live["hop"], live["steps"], live["threads"]) == (48, 8, 3, 2)
    assert live["guidance"] == 1.0
    assert abs(live["budget_ms"] - 1e3 * 8 / 30) < 1e-6


def test_bad_live_hop_is_one_line_error(tmp_path):
    r = subprocess.run([str(MOTUS), "bench", "model", "--live-frames", "32", "--live-hop", "32"],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode != 0
    lines = [l for l in r.stderr.strip().splitlines() if l.strip()]
    assert len(lines) == 1 and "--live-hop" in lines[0], r.stderr


def test_bench_hop_is_the_live_streams_cadence(tmp_path):
    """A real `motus live` run launches one window per bench hop of speech."""
    j, _ = bench(tmp_path)
    a, sr = sf.read(SAMPLE, dtype="float32")
    seconds = 3.0
    wav = tmp_path / "speech.wav"
    sf.write(wav, a[: int(seconds * sr)], sr)
    stats = tmp_path / "stats.json"
    r = subprocess.run([str(MOTUS), "live", "--audio", str(wav), "--realtime", "--stats-json", str(stats),
                        "--out-bvh", str(tmp_path / "live.bvh")], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(stats.read_text())
    frames = int(round(seconds * 30))
    expect = frames / j["live"]["hop"]
    assert abs(s["windows"] - expect) <= 2, (s["windows"], expect)
    assert np.isfinite(j["live"]["rtf"]) and j["live"]["rtf"] > 0
