"""The cross-validation (motus_train.cv, issue #32): the folds hold whole paired takes out, a model
that trained on a fold's held-out take is refused from its recorded provenance, and a tiny real
run (the tiny random model, a few seconds of the real paired takes) gives the report's shape."""
import dataclasses
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from safetensors import safe_open
from safetensors.numpy import load_file, save_file

from motus_train import corpus, cv, export, folds, layouts, provenance, train

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"
TINY = ROOT / "tests" / "data" / "stream_tiny_random.safetensors"
SHIPPED = ROOT / "assets" / "models" / "default.safetensors"
needs_data = pytest.mark.skipif(not (SHARED / "paired").is_dir(), reason="../shared/data not present")


def with_provenance(src: Path, out: Path, takes) -> Path:
    """src's weights with a recorded provenance of `takes` (what train writes into motus.info)."""
    with safe_open(str(src), "np") as f:
        meta = dict(f.metadata())
    info = json.loads(meta.get("motus.info", "{}"))
    info["provenance"] = {"takes": sorted(takes), "unrecorded": []}
    meta["motus.info"] = json.dumps(info)
    save_file(load_file(str(src)), str(out), metadata=meta)
    return out


@needs_data
def test_each_fold_holds_out_one_beat2_and_one_zeggs_take_whole(tmp_path):
    paired = {provenance.take_name(t.name) for t in layouts.discover(SHARED / "paired") if t.wav is not None}
    assert len(paired) == 4 and folds.paired_takes() == paired          # every paired take is some fold's
    assert sum(len(t) for t in folds.FOLDS.values()) == len(paired)      # ... and only one fold's
    for fold in folds.FOLDS:
        c, _ = cv.fold_corpus(fold, tmp_path, SHARED)
        val = [x for x in c.val if x.audio is not None]
        assert {provenance.take_name(x.name) for x in val} == set(folds.held_out(fold))
        assert sorted({x.source for x in val}) == ["beat2", "zeggs"]
        trained = {provenance.take_name(x.name) for x in c.train if x.audio is not None}
        assert trained == paired - folds.held_out(fold)                   # whole takes: no head, no mirror left
        full = {x.name: x.frames for x in val}
        for t in layouts.discover(SHARED / "paired"):
            if t.wav is not None and provenance.take_name(t.name) in folds.held_out(fold):
                assert t.name in full                                     # the mirror goes with its take


def tiny_train(data_dir: Path, out: Path, init: Path | None = None) -> Path:
    ck = out.with_suffix(".pt")
    args = ["--phase", "finetune", "--size", "tiny", "--data", str(data_dir), "--out", str(ck), "--steps", "1",
            "--eval-every", "100", "--device", "cpu", "--tokens", "240", "--max-frames", "60"]
    assert train.main(args + (["--init", str(init)] if init else [])) == 0
    assert export.main(["--checkpoint", str(ck), "--out", str(out)]) == 0
    return out


def write(c, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "corpus.pkl", "wb") as f:
        pickle.dump(c, f)
    return folder


def test_a_model_that_trained_on_a_held_out_take_is_refused(tmp_path):
    # A corpus whose training split holds fold A's BEAT2 take (as --val-tail would: its head).
    c = corpus.synthetic(frames=120)
    c.train[0] = dataclasses.replace(c.train[0], name="2_scott_0_2_2")
    first = tiny_train(write(c, tmp_path / "with"), tmp_path / "first.safetensors")
    assert "2_scott_0_2_2" in provenance.file_info(first)["provenance"]["takes"]
    with pytest.raises(cv.CVError, match="fold A.*refused.*2_scott_0_2_2"):
        cv.check_model("A", first)
    assert cv.check_model("B", first)["trained_on"] == provenance.file_info(first)["provenance"]["takes"]
    # Its descendant trained on a clean corpus inherits what it saw.
    clean = write(corpus.synthetic(frames=120, seed=1), tmp_path / "clean")
    second = tiny_train(clean, tmp_path / "second.safetensors", init=first)
    with pytest.raises(cv.CVError, match="2_scott_0_2_2"):
        cv.check_model("A", second)
    # A lineage that cannot be told is refused, and the registry can vouch for a file by its hash.
    with pytest.raises(cv.CVError, match="not known"):
        cv.check_model("A", TINY)
    third = tiny_train(clean, tmp_path / "third.safetensors", init=TINY)
    with pytest.raises(cv.CVError, match="not known.*recorded nothing"):
        cv.check_model("A", third)
    reg = {provenance.sha256(TINY): {"name": "tiny", "takes": ["001_Neutral_0_x_1_0"]}}
    assert cv.check_model("A", third, reg)
    with pytest.raises(cv.CVError, match="001_Neutral_0_x_1_0"):
        cv.check_model("B", third, reg)


def test_the_shipped_model_scores_fold_a_only():
    assert "registry" in cv.check_model("A", SHIPPED)["known_from"]   # through the registry, by SHA-256
    with pytest.raises(cv.CVError, match="refused.*2_scott_0_1_1"):
        cv.check_model("B", SHIPPED)


@needs_data
def test_the_training_takes_tempo_is_the_other_folds_inverse(tmp_path):
    # each speaker has two paired takes, one held out per fold: fold A's ratio (B's held-out take
    # over A's) and fold B's (A's over B's) multiply to 1, up to the ZEGGS mirror's few frames
    ratios = {}
    for fold in folds.FOLDS:
        c, _ = cv.fold_corpus(fold, tmp_path, SHARED)
        for x in c.val:
            if x.audio is not None and "_mirror" not in x.name:
                ratios[(fold, x.source)] = cv.training_capture_speed(c, x.name)
    for source in ("beat2", "zeggs"):
        a, b = ratios[("A", source)], ratios[("B", source)]
        assert a != pytest.approx(1.0, abs=0.05)                          # the takes do differ in tempo
        assert a * b == pytest.approx(1.0, rel=0.05), source
    # over the first seconds only, the held-out side of the ratio changes
    c, _ = cv.fold_corpus("A", tmp_path, SHARED)
    take = next(x.name for x in c.val if x.source == "beat2")
    assert cv.training_capture_speed(c, take, seconds=5) != pytest.approx(cv.training_capture_speed(c, take))


def test_provenance_take_names_fold_mirrors_and_tails():
    assert provenance.take_name("001_Neutral_0_mirror_x_1_0") == "001_Neutral_0_x_1_0"
    assert provenance.take_name("2_scott_0_1_1_mirrored") == "2_scott_0_1_1"
    assert provenance.take_name("2_scott_0_2_2@tail") == "2_scott_0_2_2"


@needs_data
def test_report_on_a_tiny_real_run(tmp_path, capsys):
    model = with_provenance(TINY, tmp_path / "tiny_b.safetensors", folds.held_out("A"))
    out, md = tmp_path / "cv.json", tmp_path / "cv.md"
    args = ["--model", f"B={model}", "--seeds", "0", "1", "--smooth", "4", "0", "--seconds", "8",
            "--corpora", str(tmp_path / "corpora"), "--threads", "1", "--json", str(out), "--markdown", str(md)]
    assert cv.main(args) == 0
    res = json.loads(out.read_text())
    held = folds.held_out("B")
    assert res["provenance"]["B"]["held_out"] == sorted(held) and res["settings"]["seeds"] == [0, 1]
    assert len(res["runs"]) == 2 * 2 * 2                                  # takes x seeds x smoothing
    assert {r["take"] for r in res["runs"]} == held
    assert list(res["tables"]) == ["offline/retrieval=model/smooth=4", "offline/retrieval=model/smooth=0"]
    for t in res["tables"].values():
        assert sorted(r["speaker"] for r in t["rows"]) == ["BEAT2 scott", "ZEGGS"]
        assert sorted(m["speaker"] for m in t["mean"]) == ["BEAT2 scott", "ZEGGS"]
        for r in t["rows"]:
            assert r["seeds"] == [0, 1]
            for col, system, metric in cv.COLUMNS:
                assert np.isfinite(r[col]), col
                want = np.mean([x["scores"][system][metric] for x in res["runs"]
                                if x["take"] == r["take"] and x["smooth"] == t["smooth"]])
                assert r[col] == pytest.approx(want)
            assert r["fgd_min"] <= r["fgd"] <= r["fgd_max"]
    # the low-pass (the tiny file has none of its own) is applied only where asked for
    sm, raw = (res["tables"][k]["rows"][0]["jerk_ratio"]
               for k in ("offline/retrieval=model/smooth=4", "offline/retrieval=model/smooth=0"))
    assert sm != raw
    text = md.read_text()
    assert text.count("| speaker | fold (held out) |") == 2 and text.count("mean over folds B") == 4
    head = next(line for line in text.splitlines() if line.startswith("| speaker | fold"))
    rows = [line for line in text.splitlines() if line.startswith("| BEAT2") or line.startswith("| ZEGGS")
            or line.startswith("|---")]
    assert {line.count("|") for line in rows if "within" not in line and "live " not in line} == {head.count("|")}
    row = res["tables"]["offline/retrieval=model/smooth=4"]["rows"][0]
    assert f"| {row['speed_ratio']:.2f} ({row['speed_ratio_training']:.2f}) |" in text   # the model's speed, its takes'
    # a result from before the training takes' tempo was reported still summarises, with a dash
    old = [dict(r, scores={k: v for k, v in r["scores"].items() if k != "training_capture"}) for r in res["runs"]]
    t = cv.summarise(old)["offline/retrieval=model/smooth=4"]
    assert np.isnan(t["rows"][0]["speed_ratio_training"]) and t["rows"][0]["fgd"] == row["fgd"]
    assert f"| {row['speed_ratio']:.2f} (–) |" in cv.markdown(dict(res, tables={"x": t}))
    # ... and one from before the speed following: that column alone is missing
    old = [dict(r, scores=dict(r["scores"], model={k: v for k, v in r["scores"]["model"].items() if k != "speed_follow"}))
           for r in res["runs"]]
    t = cv.summarise(old)["offline/retrieval=model/smooth=4"]["rows"][0]
    assert np.isnan(t["speed_follow"]) and t["speed_follow_random"] == row["speed_follow_random"]
    # a figure that is undefined (a take under 6 s) is null in the file, strict JSON, and NaN again when read
    short = dict(res, runs=[dict(r, scores=dict(r["scores"], model=dict(r["scores"]["model"], speed_follow=float("nan"))))
                            for r in res["runs"]])
    short["tables"] = cv.summarise(short["runs"])
    cv.write_report(short, str(tmp_path / "short.json"), None)

    def no_constants(name):
        raise AssertionError(f"{name} is not JSON")
    strict = json.loads((tmp_path / "short.json").read_text(), parse_constant=no_constants)
    assert strict["runs"][0]["scores"]["model"]["speed_follow"] is None
    back = cv.load_result(tmp_path / "short.json")
    assert np.isnan(back["runs"][0]["scores"]["model"]["speed_follow"])
    assert np.isnan(cv.summarise(back["runs"])["offline/retrieval=model/smooth=4"]["rows"][0]["speed_follow"])
    # the same run in two halves (each smoothing on its own), merged: the same report
    halves = []
    for sm in ("4", "0"):
        part = dict(res, runs=[r for r in res["runs"] if r["smooth"] == sm])
        part["settings"] = dict(res["settings"], smooth=[sm])
        halves.append(tmp_path / f"half{sm}.json")
        halves[-1].write_text(json.dumps(part))
    assert cv.main(["merge", *map(str, halves), "--json", str(tmp_path / "merged.json")]) == 0
    merged = json.loads((tmp_path / "merged.json").read_text())
    assert merged["tables"] == res["tables"] and merged["settings"]["smooth"] == ["4", "0"]
    assert cv.main(["merge", str(halves[0]), str(halves[0]), "--json", str(tmp_path / "twice.json")]) == 1
    assert "in another result too" in capsys.readouterr().err
    # the same model for fold A trained on A's held-out takes: refused, nothing written
    assert cv.main(["--model", f"A={model}", "--json", str(tmp_path / "a.json"), "--corpora", str(tmp_path / "corpora")]) == 1
    assert "refused" in capsys.readouterr().err and not (tmp_path / "a.json").exists()


@needs_data
def test_retrieval_variants_retrieve_from_a_library_without_the_folds_takes(tmp_path):
    model = with_provenance(TINY, tmp_path / "tiny_b.safetensors", folds.held_out("A"))
    out, corpora = tmp_path / "cv.json", tmp_path / "corpora"
    args = ["--model", f"B={model}", "--seeds", "0", "--smooth", "0", "--seconds", "4", "--corpora", str(corpora),
            "--threads", "1", "--retrieval", "off", "guide:1", "--json", str(out)]
    assert cv.main(args) == 0
    res = json.loads(out.read_text())
    assert list(res["tables"]) == ["offline/retrieval=off/smooth=0", "offline/retrieval=guide:1/smooth=0"]
    from motus_train.native import load_native
    lib = load_native("library").Library.load(res["settings"]["libraries"]["B"])
    names = {provenance.take_name(t["name"]) for t in lib.takes if t["speech"]}
    assert names and not names & folds.held_out("B")                      # held-out takes and mirrors left out
    assert names == folds.held_out("A")                                   # ... and nothing else
    off, guide = ({r["take"]: r["scores"] for r in res["runs"] if r["retrieval"] == k} for k in ("off", "guide:1"))
    for take in folds.held_out("B"):
        assert off[take]["random_clip"] == guide[take]["random_clip"]     # the same baselines
        assert off[take]["model"]["fgd"] != guide[take]["model"]["fgd"]   # the capture moved the model
    for bad in (["guide"], ["rag:0.5"], ["init:0"], ["inpaint:x"]):
        assert cv.main([*args[:-5], "--retrieval", *bad, "--json", str(tmp_path / "bad.json")]) == 1


@needs_data
def test_live_rows_carry_latency_and_follow_the_low_pass(tmp_path):
    model = with_provenance(TINY, tmp_path / "tiny_b.safetensors", folds.held_out("A"))
    build = Path(__import__("os").environ.get("MOTUS_BUILD", ROOT / "build"))
    out = tmp_path / "live.json"
    assert cv.main(["--model", f"B={model}", "--seeds", "0", "--smooth", "4", "0", "--seconds", "3", "--live-only",
                    "--motus-bin", str(build / "bin" / "motus"), "--corpora", str(tmp_path / "corpora"),
                    "--threads", "1", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert list(res["tables"]) == ["live/retrieval=model/smooth=4", "live/retrieval=model/smooth=0"]
    for t in res["tables"].values():
        for r in t["rows"]:
            assert r["live_latency_p95_ms"] > 0 and r["live_deadline_misses"] >= 0
    # the cutoff reaches motus live: its motion with and without the low-pass differs
    jerk = {k: [r["jerk_ratio"] for r in t["rows"]] for k, t in res["tables"].items()}
    assert jerk["live/retrieval=model/smooth=4"] != jerk["live/retrieval=model/smooth=0"]
    assert all(r["live"].get("smoothing", {}).get("cutoff_hz", 0.0) == (4.0 if r["smooth"] == "4" else 0.0) for r in res["runs"])


def test_bars_are_the_issues_done_when_on_a_mean_row():
    m = {"fgd": 10.0, "fgd_random": 60.0, "fgd_nn": 20.0, "beat_align": 0.77, "beat_align_capture": 0.78,
         "beat_align_random": 0.73, "speed_ratio": 0.95, "diversity": 5.0, "diversity_capture": 6.0, "jerk_ratio": 1.1,
         "speed_hellinger": 0.15, "speed_hellinger_random": 0.40, "speed_hellinger_nn": 0.27}
    assert all(cv.bars(m).values()) and list(cv.bars(m)) == list(cv.BARS)
    for key, value, bar in (("fgd", 20.5, "fgd"), ("beat_align", 0.84, "beat_align"), ("speed_ratio", 0.79, "speed"),
                            ("speed_ratio", 1.21, "speed"), ("diversity", 4.7, "diversity"), ("jerk_ratio", 1.21, "jerk"),
                            ("speed_hellinger", 0.28, "hellinger")):
        b = cv.bars({**m, key: value})
        assert not b[bar] and sum(b.values()) == len(cv.BARS) - 1, (key, value)


def test_mean_pose_floor_and_live_against_offline_on_mean_rows():
    m = {"speaker": "ZEGGS", "fgd": 22.0, "fgd_random": 54.3, "fgd_nn": 44.7, "fgd_mean_pose": 15.4,
         "beat_align": 0.60, "beat_align_capture": 0.61, "beat_align_random": 0.49, "speed_ratio": 0.86,
         "diversity": 6.9, "diversity_capture": 6.4, "jerk_ratio": 0.48, "speed_hellinger": 0.30,
         "speed_hellinger_random": 0.38, "speed_hellinger_nn": 0.34}
    assert cv.bars(m)["fgd"] and not cv.floors(m)["fgd_below_mean_pose"]    # a statue would pass FGD here
    assert cv.floors({**m, "fgd_mean_pose": 97.1})["fgd_below_mean_pose"]
    # live: FGD 10 % better (within), speed 1.30 against 0.86 (further from 1: worse), jerk 0.9
    # against 0.48 (closer to the capture's: better)
    live = {**m, "fgd": 19.8, "speed_ratio": 1.30, "jerk_ratio": 0.9}
    tables = {"offline/retrieval=model/smooth=model": {"mode": "offline", "mean": [m]},
              "live/retrieval=model/smooth=model": {"mode": "live", "mean": [live]},
              "live/retrieval=off/smooth=model": {"mode": "live", "mean": [live]}}     # no offline pair: skipped
    a = cv.agreement(tables)
    assert list(a) == ["retrieval=model/smooth=model"]
    figs = a["retrieval=model/smooth=model"]["speakers"]["ZEGGS"]
    assert [f for f, _ in cv.AGREEMENT] == list(figs)
    assert figs["fgd"]["within"] and figs["fgd"]["relative"] == pytest.approx(0.1)
    assert not figs["speed_ratio"]["within"] and figs["speed_ratio"]["live_is"] == "worse"
    assert not figs["jerk_ratio"]["within"] and figs["jerk_ratio"]["live_is"] == "better"
    assert cv.agreement({**tables, "live/retrieval=model/smooth=model": {"mode": "live", "mean": [
        {**m, "jerk_ratio": 0.3}]}})["retrieval=model/smooth=model"]["speakers"]["ZEGGS"]["jerk_ratio"]["live_is"] == "worse"
    assert a["retrieval=model/smooth=model"]["within"] == 4 and a["retrieval=model/smooth=model"]["worse"] == 1
    # a speed ratio is judged by its distance from 1 either way: 0.86 -> 0.7 is worse, 0.7 -> 0.95 better
    slow = cv.agreement({**tables, "live/retrieval=model/smooth=model": {"mode": "live", "mean": [
        {**m, "speed_ratio": 0.7}]}})["retrieval=model/smooth=model"]["speakers"]["ZEGGS"]["speed_ratio"]
    assert slow["live_is"] == "worse"
    fast_ok = cv.agreement({**tables, "offline/retrieval=model/smooth=model": {"mode": "offline", "mean": [
        {**m, "speed_ratio": 0.7}]}, "live/retrieval=model/smooth=model": {"mode": "live", "mean": [
        {**m, "speed_ratio": 0.95}]}})["retrieval=model/smooth=model"]["speakers"]["ZEGGS"]["speed_ratio"]
    assert fast_ok["live_is"] == "better"
    text = cv.markdown({"settings": {"seeds": [0, 1], "seconds": 0}, "provenance": {}, "tables": {}, "agreement": a})
    assert "4 of 6 figures within 10%, live worse on 1" in text
    assert "| ZEGGS | speed_ratio | 0.860 | 1.300 | 51% | live worse |" in text
