"""The conversational motion library through the CLI and the binding, on real capture built at run
time from ../shared/data (ZEGGS is never committed in any form): the shipped BEAT2 library is what
`motus library build` makes from the data, `info` and the loader's errors are one line, and the
runtime's GENEA proxies equal training/motus_train/metrics.py's on the same motion, computed live
on both sides, in `motus eval`'s JSON as well."""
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
SHIPPED = ROOT / "assets" / "library" / "beat2.safetensors"
TAKE = SHARED / "paired" / "beat2" / "2_scott_0_2_2"
pytestmark = pytest.mark.skipif(not TAKE.with_suffix(".npz").exists(), reason="../shared/data not present")


def motus(*args, **kw):
    return subprocess.run([str(MOTUS), *map(str, args)], capture_output=True, text=True, timeout=600, cwd=ROOT, **kw)


def native():
    from motus_train.native import load_native
    return load_native("library")


def read_safetensors(path):
    """(metadata, {name: array}) without the runtime: the file as any safetensors reader sees it."""
    raw = pathlib.Path(path).read_bytes()
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8:8 + n])
    meta = header.pop("__metadata__")
    data = raw[8 + n:]
    arrays = {k: np.frombuffer(data[v["data_offsets"][0]:v["data_offsets"][1]], np.float32).reshape(v["shape"])
              for k, v in header.items()}
    return meta, arrays


@pytest.fixture(scope="module")
def full_library(tmp_path_factory):
    out = tmp_path_factory.mktemp("lib") / "all.safetensors"
    r = motus("library", "build", "--data", SHARED, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return out


def test_shipped_library_is_what_build_makes_from_the_data(tmp_path):
    out = tmp_path / "beat2.safetensors"
    r = motus("library", "build", "--data", SHARED, "--out", out, "--include-licence", "CC-BY-NC-4.0")
    assert r.returncode == 0, r.stderr
    assert "3 takes (2 with speech)" in r.stdout
    shipped_meta, shipped = read_safetensors(SHIPPED)
    built_meta, built = read_safetensors(out)
    # Takes, provenance, attribution, format versions; not which motus release wrote the file.
    strip = lambda m: {k: {**json.loads(v), "built_by": None} if k == "motus.library" else v for k, v in m.items()}
    assert strip(shipped_meta) == strip(built_meta)
    assert shipped.keys() == built.keys()
    for k in built:
        # the same code on the same data; another compiler may round the last bits differently
        np.testing.assert_allclose(shipped[k], built[k], rtol=1e-5, atol=1e-5, err_msg=k)
    header = json.loads(built_meta["motus.library"])
    assert {t["licence"] for t in header["takes"]} == {"CC-BY-NC-4.0"}
    assert "BEAT" in header["attribution"]["beat2"] and "zeggs" not in header["attribution"]


def test_info_lists_takes_and_json(full_library):
    r = motus("library", "info", full_library)
    assert r.returncode == 0, r.stderr
    assert "9 takes" in r.stdout and "2_scott_0_85_85" in r.stdout and "004_Neutral_3_mirror_x_1_0" in r.stdout
    r = motus("library", "info", full_library, "--json")
    info = json.loads(r.stdout)
    assert info["speakers"] == ["beat2_scott", "zeggs_actress"]
    by = {t["name"]: t for t in info["takes"]}
    assert by["067_Speech_2_x_1_0"]["speech"] == "paired/zeggs/067_Speech_2_x_1_0.wav"
    assert by["002_Neutral_1_x_1_0"]["speech"] == ""
    assert by["001_Neutral_0_mirror_x_1_0"]["group"] == "001_Neutral_0_x_1_0"
    assert sum(t["frames"] for t in info["takes"]) == info["frames"]


def test_cv_fold_library_leaves_the_held_out_takes_out(tmp_path):
    out = tmp_path / "fold.safetensors"
    r = motus("library", "build", "--data", SHARED, "--out", out, "--exclude", "2_scott_0_2_2",
              "--exclude", "001_Neutral_0_x_1_0", "--quiet")
    assert r.returncode == 0, r.stderr
    lib = native().Library.load(str(out))
    names = {t["name"] for t in lib.takes}
    assert not names & {"2_scott_0_2_2", "001_Neutral_0_x_1_0", "001_Neutral_0_mirror_x_1_0"}
    assert {"2_scott_0_1_1", "067_Speech_2_x_1_0"} <= names
    r = motus("library", "build", "--data", SHARED, "--out", out, "--exclude", "2_scott_0_9_9")
    errors = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 1 and len(errors) == 1 and "2_scott_0_9_9" in errors[0], r.stderr


@pytest.mark.parametrize("damage", ["truncated", "version", "nan"])
def test_damaged_library_is_one_line_exit_1(full_library, tmp_path, damage):
    raw = bytearray(full_library.read_bytes())
    n = int.from_bytes(raw[:8], "little")
    if damage == "truncated":
        raw = raw[: len(raw) // 3]
    elif damage == "version":
        raw[8:8 + n] = raw[8:8 + n].replace(b'"motus.library_version":"1"', b'"motus.library_version":"7"')
    else:
        header = json.loads(raw[8:8 + n])
        at = 8 + n + header["motion"]["data_offsets"][0] + (100 * 316 + 20) * 4
        raw[at:at + 4] = np.float32(np.nan).tobytes()
    bad = tmp_path / f"{damage}.safetensors"
    bad.write_bytes(bytes(raw))
    r = motus("library", "info", bad)
    errors = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 1 and len(errors) == 1 and str(bad) in errors[0], r.stderr
    assert {"truncated": "truncated", "version": "format version 7", "nan": "non-finite value at row 100"}[damage] in errors[0]


def test_binding_search_finds_the_window_and_honours_exclusion(full_library):
    lib = native().Library.load(str(full_library))
    names = [t["name"] for t in lib.takes]
    i = names.index("067_Speech_2_x_1_0")
    window = lib.motion(i)[400:432]
    (take, start, dist), *rest = lib.search(window, k=4, speaker="zeggs_actress")
    assert (take, start) == (i, 400) and dist < 1e-3 and len(rest) == 3
    out = lib.search(window, k=20, exclude=lib.takes_named("067_Speech_2_x_1_0"))
    assert all(t != i and d > 1e-3 for t, _, d in out)
    s = names.index("2_scott_0_1_1")
    (take, start, dist), = lib.search(lib.speech(s)[90:150], speech=True)
    assert (take, start) == (s, 90) and dist < 1e-2


def test_runtime_genea_proxies_equal_metrics_py(full_library):
    import torch  # noqa: F401  (fgd.eval_positions runs the representation's FK in torch)
    from motus_train import fgd, metrics as M
    nat = native()
    lib = nat.Library.load(str(full_library))
    names = [t["name"] for t in lib.takes]
    pairs = [("2_scott_0_1_1", "2_scott_0_2_2"), ("067_Speech_2_x_1_0", "001_Neutral_0_x_1_0"),
             ("2_scott_0_85_85", "002_Neutral_1_x_1_0")]
    for a, b in pairs:
        ra, rb = lib.motion(names.index(a)), lib.motion(names.index(b))
        n = min(len(ra), len(rb), 1500)
        ra, rb = ra[:n], rb[:n]
        pa_py, pb_py = fgd.eval_positions(ra), fgd.eval_positions(rb)
        pa, pb = nat.eval_positions(ra), nat.eval_positions(rb)
        np.testing.assert_allclose(pa, pa_py, atol=2e-5)
        # each side on its own positions: the whole chain, C++ against Python
        for f_c, f_py in ((nat.mean_acceleration, M.mean_acceleration), (nat.mean_jerk, M.mean_jerk)):
            assert f_c(pa) == pytest.approx(f_py(pa_py), rel=1e-4), (a, f_py.__name__)
        assert nat.speed_hellinger(pa, pb) == pytest.approx(M.speed_hellinger(pa_py, pb_py), abs=2e-3), (a, b)
        # on the same positions the definitions agree to rounding
        assert nat.speed_hellinger(pa_py, pb_py) == pytest.approx(M.speed_hellinger(pa_py, pb_py), abs=1e-9)
        assert nat.mean_jerk(pa_py) == pytest.approx(M.mean_jerk(pa_py), rel=1e-5)
        assert 0.0 < M.speed_hellinger(pa_py, pb_py) < 1.0
        # the speed following: two takes' phrasings are unrelated, a take follows itself
        assert nat.speed_follow(pa, pb) == pytest.approx(M.speed_follow(pa_py, pb_py), abs=2e-3), (a, b)
        assert nat.speed_follow(pa_py, pb_py) == pytest.approx(M.speed_follow(pa_py, pb_py), abs=1e-5)
        assert abs(M.speed_follow(pa_py, pb_py)) < 0.9 and nat.speed_follow(pa, pa) == pytest.approx(1.0, abs=1e-9)
    assert np.isnan(nat.speed_follow(pa[:150], pb[:150]))   # under three 2-s windows: no figure


def test_motus_eval_reports_runtime_genea_beside_python(tmp_path):
    # A 12 s excerpt scored by `motus eval`: the runtime's "genea" block adds the proxies for the
    # model (the same motion the Python scorer scores: the same figures) and for the library's
    # random-clip and nearest-neighbour baselines, the held-out take left out.
    a, sr = sf.read(TAKE.with_suffix(".wav"), dtype="float32")
    sf.write(tmp_path / "speech.wav", a[: 12 * sr], sr)
    d = np.load(TAKE.with_suffix(".npz"))
    np.savez(tmp_path / "motion.npz", poses=d["poses"][:360], trans=d["trans"][:360],
             mocap_frame_rate=d["mocap_frame_rate"])
    out = tmp_path / "eval.json"
    r = motus("eval", "--model", ROOT / "assets/models/default.safetensors", "--audio", tmp_path / "speech.wav",
              "--reference", tmp_path / "motion.npz", "--reference-format", "beat2", "--json", out, "--steps", "4",
              "--corpus", tmp_path / "corpus", "--library", SHIPPED, "--exclude", "2_scott_0_2_2")
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    g = res["genea"]
    assert g["frames"] == 360 and g["library"]["excluded"] == ["2_scott_0_2_2"]
    assert g["library"]["speaker"] == "beat2_scott"
    for m in ("acc_ratio", "jerk_ratio"):
        assert g["model"][m] == pytest.approx(res["model"][m], rel=1e-4), m
    assert g["model"]["speed_hellinger"] == pytest.approx(res["model"]["speed_hellinger"], abs=2e-3)
    assert g["model"]["speed_follow"] == pytest.approx(res["model"]["speed_follow"], abs=2e-3)
    assert g["reference"]["mean_jerk"] == pytest.approx(res["reference"]["mean_jerk"], rel=1e-4)
    for s in ("random_clip", "nearest_neighbour"):
        assert 0 < g[s]["speed_hellinger"] < 1 and g[s]["jerk_ratio"] > 0, s
    assert "GENEA proxies (runtime" in r.stdout
    r = motus("eval", "--audio", tmp_path / "speech.wav", "--reference", tmp_path / "motion.npz",
              "--reference-format", "beat2", "--json", out, "--library", SHIPPED, "--exclude", "nope")
    errors = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 1 and len(errors) == 1 and "--exclude nope" in errors[0], r.stderr


def test_bench_library_reports_against_its_baseline(full_library):
    # The search and the direct loop over the same distance must pick the same nearest windows;
    # the figures themselves are reported, never judged here (no wall-clock thresholds).
    r = motus("bench", "library", "--library", full_library, "--queries", "10")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "(baseline)" in r.stdout and "of baseline" in r.stdout
    agree = [line.split()[-3:] for line in r.stdout.splitlines() if "agrees with the baseline" in line]
    assert agree == [["10", "/", "10"]], r.stdout


def test_a_take_is_found_by_its_speech_and_silence_matches_none():
    # Library.take_with_speech: the recording a piece of speech was cut from, by content alone.
    from motus_train.native import load_native
    feat, lib = load_native("features"), native().Library.load(str(SHIPPED))
    audio, sr = sf.read(TAKE.with_suffix(".wav"), dtype="float32")
    assert sr == 16000
    own = lib.takes_named(TAKE.name)
    for start in (0, 20):   # from the take's start, and cut out of its middle
        feats = np.asarray(feat.extract(audio[start * sr:(start + 10) * sr]), np.float32)
        t = lib.take_with_speech(feats, "beat2_scott")
        assert t in own and lib.takes[t]["name"] == TAKE.name
    assert lib.take_with_speech(feats, "zeggs_actress") == -1          # not that speaker's capture
    silence = np.asarray(feat.extract(np.zeros(10 * sr, np.float32)), np.float32)
    assert lib.take_with_speech(silence, "beat2_scott") == -1          # matches many places: no recording
    other, osr = sf.read(SHARED / "paired" / "zeggs" / "067_Speech_2_x_1_0.wav", dtype="float32")
    assert lib.take_with_speech(np.asarray(feat.extract(other[: 10 * osr]), np.float32), "beat2_scott") == -1
