"""`motus eval` end to end on a held-out excerpt: the engine generates, the Python metrics score the
model and the three baselines side by side; the baselines' corpus is built on the fly when absent."""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
SHARED = ROOT.parent / "shared" / "data"
TAKE = SHARED / "paired" / "beat2" / "2_scott_0_2_2"   # held out of the shipped model's training
pytestmark = pytest.mark.skipif(not TAKE.with_suffix(".npz").exists(), reason="../shared/data not present")


def excerpt(tmp_path, seconds=20):
    a, sr = sf.read(TAKE.with_suffix(".wav"), dtype="float32")
    sf.write(tmp_path / "speech.wav", a[: seconds * sr], sr)
    d = np.load(TAKE.with_suffix(".npz"))
    n = seconds * 30
    np.savez(tmp_path / "motion.npz", poses=d["poses"][:n], trans=d["trans"][:n], mocap_frame_rate=d["mocap_frame_rate"])
    return tmp_path / "speech.wav", tmp_path / "motion.npz"


def shipped_smooth_hz():
    header = (ROOT / "assets/models/default.safetensors").open("rb")
    n = int.from_bytes(header.read(8), "little")
    return json.loads(json.loads(header.read(n))["__metadata__"]["motus.config"]).get("smooth_hz", 0.0)


def run_eval(tmp_path, wav, ref, out, *extra):
    return subprocess.run([str(MOTUS), "eval", "--model", str(ROOT / "assets/models/default.safetensors"),
                           "--audio", str(wav), "--reference", str(ref), "--reference-format", "beat2",
                           "--json", str(out), "--steps", "10", "--corpus", str(tmp_path / "corpus"), *extra],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)


def test_motus_eval_prints_model_and_baselines(tmp_path):
    wav, ref = excerpt(tmp_path)
    out = tmp_path / "eval.json"
    r = run_eval(tmp_path, wav, ref, out)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "reading the paired takes" in r.stderr                      # no cache: built from ../shared
    res = json.loads(out.read_text())
    systems = ("model", "mean_pose", "random_clip", "nearest_neighbour")
    for s in systems:
        assert set(res[s]) == {"fgd", "beat_align", "diversity", "l1_div", "speed_ratio", "hand_acc_p99", "acc_ratio",
                               "jerk_ratio", "speed_hellinger", "speed_follow"}
        assert all(np.isfinite(v) for v in res[s].values())
    assert res["settings"]["generated_by"] == "engine"
    # scored as render/live publish it: through the model's output low-pass
    assert res["settings"]["smooth_hz"] == shipped_smooth_hz() > 0
    raw = tmp_path / "raw.json"
    r = run_eval(tmp_path, wav, ref, raw, "--smooth", "0")
    assert r.returncode == 0, r.stderr[-3000:]
    unsmoothed = json.loads(raw.read_text())
    assert unsmoothed["settings"]["smooth_hz"] == 0
    assert res["model"]["hand_acc_p99"] < 0.7 * unsmoothed["model"]["hand_acc_p99"]   # the shake it removes
    assert res["model"]["jerk_ratio"] < unsmoothed["model"]["jerk_ratio"]             # the proxies see it too
    assert 0 <= res["model"]["speed_hellinger"] <= 1 and res["mean_pose"]["speed_hellinger"] > 0.9
    assert res["reference"]["mean_jerk"] > 0
    assert res["mean_pose"]["speed_follow"] == 0.0 and -1 <= res["model"]["speed_follow"] <= 1   # a statue follows nothing
    assert res["mean_pose"] == unsmoothed["mean_pose"]                                # baselines untouched
    assert res["mean_pose"]["speed_ratio"] == 0 and res["mean_pose"]["beat_align"] == 0
    assert res["model"]["speed_ratio"] > 0 and res["model"]["l1_div"] > 0
    assert res["mean_pose"]["fgd"] > res["nearest_neighbour"]["fgd"]   # real motion beats a statue
    table = [line for line in r.stdout.splitlines() if line.split()[:1] and line.split()[0] in systems]
    assert [line.split()[0] for line in table] == list(systems)        # printed side by side


def test_eval_scores_exactly_what_render_writes(tmp_path):
    # One offline path: `motus eval --out-bvh` writes the motion it scored, and it is `motus render
    # --out-bvh` of the same speech with the same options, frame for frame; the Python evaluator
    # (the binding's Engine.render) scores the same motion to the same figures. Retrieval off for
    # the byte comparison: eval leaves the speech's own take out of the library (found by its
    # content), render has no reason to.
    wav, ref = excerpt(tmp_path, 12)
    scored = tmp_path / "scored.bvh"
    r = run_eval(tmp_path, wav, ref, tmp_path / "off.json", "--out-bvh", str(scored), "--seed", "3", "--retrieval", "off")
    assert r.returncode == 0, r.stderr[-3000:]
    rendered = tmp_path / "rendered.bvh"
    r = subprocess.run([str(MOTUS), "render", "--audio", str(wav), "--out-bvh", str(rendered), "--steps", "10",
                        "--seed", "3", "--retrieval", "off"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    a, b = scored.read_text(), rendered.read_text()
    assert a.count("\n") > 300 and a == b
    # With the model's retrieval, both evaluators leave the same take out and score the same motion.
    r = run_eval(tmp_path, wav, ref, tmp_path / "cli.json", "--seed", "3")
    assert r.returncode == 0, r.stderr[-3000:]
    r = python_eval(tmp_path, wav, ref, tmp_path / "py.json", "--steps", "10", "--seed", "3")
    assert r.returncode == 0, r.stderr[-3000:]
    cli, py = json.loads((tmp_path / "cli.json").read_text()), json.loads((tmp_path / "py.json").read_text())
    for m in ("speed_ratio", "l1_div", "hand_acc_p99", "beat_align", "jerk_ratio", "speed_hellinger"):
        assert abs(cli["model"][m] - py["model"][m]) <= 1e-4 * max(1.0, abs(cli["model"][m])), m


def test_a_figure_too_short_to_measure_is_null_in_strict_json(tmp_path):
    # 4 s: under the three 2-s windows that speed following needs. The file stays JSON that any
    # reader takes (null, not Python's NaN), from the Python scorer and the runtime's block alike.
    wav, ref = excerpt(tmp_path, seconds=4)
    out = tmp_path / "eval.json"
    r = run_eval(tmp_path, wav, ref, out)
    assert r.returncode == 0, r.stderr[-3000:]

    def no_constants(name):
        raise AssertionError(f"{out}: {name} is not JSON")
    res = json.loads(out.read_text(), parse_constant=no_constants)
    assert res["model"]["speed_follow"] is None and res["genea"]["model"]["speed_follow"] is None
    assert res["model"]["speed_ratio"] > 0 and res["genea"]["model"]["jerk_ratio"] > 0
    assert "speed follow n/a" in r.stdout


def test_motus_eval_bad_reference_is_one_line(tmp_path):
    wav, _ = excerpt(tmp_path, 2)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not an npz")
    r = subprocess.run([str(MOTUS), "eval", "--model", str(ROOT / "assets/models/default.safetensors"),
                        "--audio", str(wav), "--reference", str(bad), "--reference-format", "beat2",
                        "--json", str(tmp_path / "x.json"), "--steps", "2", "--corpus", str(tmp_path / "corpus")],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 1
    errors = [line for line in r.stderr.splitlines() if line.startswith("error")]
    assert len(errors) == 1 and "bad.npz" in errors[0]


def test_motus_eval_bad_smoothing_cutoff_is_one_line(tmp_path):
    wav, ref = excerpt(tmp_path, 2)
    r = run_eval(tmp_path, wav, ref, tmp_path / "x.json", "--smooth", "20")
    assert r.returncode != 0
    errors = [line for line in r.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and "--smooth" in errors[0] and "Hz" in errors[0], r.stderr


def python_eval(tmp_path, wav, ref, out, *extra, steps="4"):
    import sys
    env = dict(os.environ, MOTUS_BUILD=str(BUILD), PYTHONPATH=str(ROOT / "training"))
    return subprocess.run([sys.executable, "-m", "motus_train.eval", "--model", str(ROOT / "assets/models/default.safetensors"),
                           "--audio", str(wav), "--reference", str(ref), "--reference-format", "beat2",
                           "--json", str(out), *(["--steps", steps] if steps else []), "--threads", "1",
                           "--corpus", str(tmp_path / "corpus"), *extra],
                          capture_output=True, text=True, timeout=600, cwd=ROOT / "training", env=env)


def shipped_offline_steps():
    header = (ROOT / "assets/models/default.safetensors").open("rb")
    n = int.from_bytes(header.read(8), "little")
    return json.loads(json.loads(header.read(n))["__metadata__"]["motus.config"])["offline_steps"]


def test_python_eval_samples_at_the_models_own_steps_unless_told(tmp_path):
    # As `motus render` does: a model distilled to few steps is scored at its own count, not at 25.
    wav, ref = excerpt(tmp_path, 3)
    r = python_eval(tmp_path, wav, ref, tmp_path / "d.json", steps=None)
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.loads((tmp_path / "d.json").read_text())["settings"]["steps"] == shipped_offline_steps()
    r = python_eval(tmp_path, wav, ref, tmp_path / "bad.json", steps="0")
    errors = [line for line in r.stderr.splitlines() if line.startswith("error")]
    assert r.returncode == 1 and len(errors) == 1 and "--steps 0" in errors[0], r.stderr


def test_eval_gain_plays_the_speech_louder_or_quieter(tmp_path):
    wav, ref = excerpt(tmp_path, 10)
    runs = {}
    for g in ("0", "-12"):
        r = python_eval(tmp_path, wav, ref, tmp_path / f"g{g}.json", "--gain-db", g)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[g] = json.loads((tmp_path / f"g{g}.json").read_text())
    assert runs["-12"]["settings"]["gain_db"] == -12.0 and runs["0"]["settings"]["gain_db"] == 0.0
    # the model hears different input (same seed, same sampler); the constant baseline does not
    assert runs["-12"]["model"]["speed_ratio"] != runs["0"]["model"]["speed_ratio"]
    assert runs["-12"]["mean_pose"] == runs["0"]["mean_pose"]
    r = python_eval(tmp_path, wav, ref, tmp_path / "bad.json", "--gain-db", "40")
    assert r.returncode == 1
    errors = [line for line in r.stderr.splitlines() if line.startswith("error")]
    assert len(errors) == 1 and "--gain-db" in errors[0]


def test_eval_live_scores_what_motus_live_publishes(tmp_path):
    # `--live` replays the speech through `motus live --realtime` (4 s here) and scores the motion it
    # published, with its latency; it is live's own motion (small causal windows), not the render's.
    # Retrieval off: the shipped library holds this take, and `motus live` cannot leave it out.
    wav, ref = excerpt(tmp_path, 4)
    r = python_eval(tmp_path, wav, ref, tmp_path / "live.json", "--live", "--motus-bin", str(MOTUS), "--retrieval", "off")
    assert r.returncode == 0, r.stderr[-3000:]
    live = json.loads((tmp_path / "live.json").read_text())
    assert live["settings"]["generated_by"] == "motus live" and live["settings"]["steps"] >= 1
    assert live["live"]["windows"] > 10 and live["live"]["latency_ms"]["p50"] > 0
    assert live["model"]["speed_ratio"] > 0 and np.isfinite(live["model"]["fgd"])
    r = python_eval(tmp_path, wav, ref, tmp_path / "offline.json", "--retrieval", "off")
    assert r.returncode == 0, r.stderr[-3000:]
    offline = json.loads((tmp_path / "offline.json").read_text())
    assert offline["model"]["l1_div"] != live["model"]["l1_div"]
    assert offline["mean_pose"] == live["mean_pose"]   # same reference, same baselines
    # With retrieval, a library that holds the speech's own take is refused before anything runs.
    wav8, ref8 = excerpt(tmp_path, 8)
    r = python_eval(tmp_path, wav8, ref8, tmp_path / "own.json", "--live", "--motus-bin", str(MOTUS))
    errors = [line for line in r.stderr.splitlines() if line.startswith("error")]
    assert r.returncode == 1 and len(errors) == 1 and TAKE.name in errors[0] and "motus eval --live" in errors[0]
    r = python_eval(tmp_path, wav, ref, tmp_path / "bad.json", "--live", "--gain-db", "6")
    errors = [line for line in r.stderr.splitlines() if line.startswith("error")]
    assert r.returncode == 1 and len(errors) == 1 and "--live" in errors[0]


def test_motus_eval_live_scores_the_live_pipeline(tmp_path):
    # `motus eval --live` replays the speech at wall-clock speed through the engine's own live
    # Pipeline (4 s here) and scores what it published, the GENEA proxies and the latency with it.
    wav, ref = excerpt(tmp_path, 4)
    live_bvh, offline_bvh = tmp_path / "live.bvh", tmp_path / "offline.bvh"
    r = subprocess.run([str(MOTUS), "eval", "--live", "--audio", str(wav), "--reference", str(ref), "--reference-format",
                        "beat2", "--json", str(tmp_path / "live.json"), "--corpus", str(tmp_path / "corpus"),
                        "--out-bvh", str(live_bvh)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "from the live pipeline" in r.stdout and "deadline misses" in r.stdout
    live = json.loads((tmp_path / "live.json").read_text())
    assert live["settings"]["generated_by"] == "engine (live)"
    assert live["live"]["windows"] > 10 and live["live"]["latency_ms"]["p50"] > 0
    assert live["live"]["deadline_misses"] >= 0 and live["live"]["playout_ms"]["initial"] > 0
    assert live["model"]["speed_ratio"] > 0 and np.isfinite(live["model"]["fgd"])
    assert live["genea"]["model"]["jerk_ratio"] > 0
    r = run_eval(tmp_path, wav, ref, tmp_path / "offline.json", "--out-bvh", str(offline_bvh))
    assert r.returncode == 0, r.stderr[-3000:]
    offline = json.loads((tmp_path / "offline.json").read_text())
    assert "live" not in offline and offline["settings"]["generated_by"] == "engine"
    assert offline["mean_pose"] == live["mean_pose"]                      # same reference, same baselines
    assert offline["model"]["l1_div"] != live["model"]["l1_div"]          # live's own windows, not the render's
    assert live_bvh.read_text() != offline_bvh.read_text()


def test_a_renamed_excerpt_of_a_library_take_is_found_by_its_speech(tmp_path):
    # The excerpt is named speech.wav / motion.npz, not after its take: the shipped library's copy of
    # the take is still left out of the baselines and the retrieval, found by the speech's content.
    wav, ref = excerpt(tmp_path, 8)
    r = run_eval(tmp_path, wav, ref, tmp_path / "own.json")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "matched by content" in r.stderr and TAKE.name in r.stderr
    assert json.loads((tmp_path / "own.json").read_text())["genea"]["library"]["excluded"] == [TAKE.name]
    # Other speech under the same motion matches no take: nothing is left out.
    other, sr = sf.read(SHARED / "paired" / "zeggs" / "067_Speech_2_x_1_0.wav", dtype="float32")
    sf.write(tmp_path / "other.wav", other[: 8 * sr], sr)
    r = run_eval(tmp_path, tmp_path / "other.wav", ref, tmp_path / "other.json")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "matched by content" not in r.stderr
    assert json.loads((tmp_path / "other.json").read_text())["genea"]["library"]["excluded"] == []
