"""Leave-one-take-out cross-validation over the paired takes (issue #32): whole takes held out,
two folds (motus_train.folds: one BEAT2 and one ZEGGS take out in each), several seeds, each fold
scored with a model that never trained on its held-out takes.

  python -m motus_train.cv --model A=../assets/models/default.safetensors \\
      --model B=runs/cv/B/model.safetensors --json runs/cv/cv.json --markdown runs/cv/cv.md
  python -m motus_train.cv ... --live            # also what `motus live --realtime` publishes (real time)

Each fold's model must prove it has not seen that fold's takes: its recorded provenance
(motus.info `provenance`, written by train) or its entry in provenance_registry.json
(motus_train/provenance.py); a model that trained on a held-out take, or whose lineage is not
known, is refused before anything is scored. The baselines (random clip, nearest neighbour) draw
on the fold's training takes only. Scores come from motus_train.eval (one scorer): for each
speaker and fold, the model's FGD against the random clip's and the nearest neighbour's,
BeatAlign (model, random clip, capture), mean speed ratio, diversity (and the capture's), jerk
ratio and joint-speed Hellinger distance (model, random clip, nearest neighbour), as the mean
over seeds; then the mean over folds per speaker. Offline (the engine's render path) and, with
--live, live; each with the model's output low-pass and without it (--smooth model 0).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from . import eval as E
from . import folds, native, provenance

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CORPORA = REPO / "training" / "runs" / "cv" / "eval"
SPEAKERS = {"beat2_scott": "BEAT2 scott", "zeggs_actress": "ZEGGS"}
# (column, system, metric) of the table, plus the GENEA proxies.
COLUMNS = (("fgd", "model", "fgd"), ("fgd_random", "random_clip", "fgd"), ("fgd_nn", "nearest_neighbour", "fgd"),
           ("fgd_mean_pose", "mean_pose", "fgd"),
           ("beat_align", "model", "beat_align"), ("beat_align_random", "random_clip", "beat_align"),
           ("beat_align_capture", "reference", "beat_align"), ("speed_ratio", "model", "speed_ratio"),
           ("diversity", "model", "diversity"), ("diversity_capture", "reference", "diversity"),
           ("jerk_ratio", "model", "jerk_ratio"), ("speed_hellinger", "model", "speed_hellinger"),
           ("speed_hellinger_random", "random_clip", "speed_hellinger"),
           ("speed_hellinger_nn", "nearest_neighbour", "speed_hellinger"),
           ("speed_ratio_training", "training_capture", "speed_ratio"),
           ("speed_follow", "model", "speed_follow"), ("speed_follow_random", "random_clip", "speed_follow"),
           ("speed_follow_nn", "nearest_neighbour", "speed_follow"))
# Columns a result written before they existed may lack (NaN in its tables, '–' in the markdown).
OPTIONAL = {"speed_ratio_training", "speed_follow", "speed_follow_random", "speed_follow_nn"}


class CVError(Exception):
    pass


def training_capture_speed(corpus, take: str, seconds: float = 0.0) -> float:
    """The mean joint speed of the fold's paired training takes of the held-out take's speaker, as a
    ratio to the held-out capture's (over the part scored). It is the tempo the fold's model learned
    that speaker's speech-to-motion from: a model speed ratio near it follows the speaker's
    average; one nearer 1 than it follows what this speech asks for (issue 32)."""
    from . import fgd as F
    from . import metrics as M
    held = next(c for c in corpus.val if c.name == take)
    ref = held.rep[: int(round(seconds * 30))] if seconds else held.rep
    own = [c for c in corpus.train if c.audio is not None and c.identity == held.identity]
    if not own:
        return float("nan")
    speeds = np.concatenate([M.joint_speed(F.eval_positions(c.rep)) for c in own])
    return float(speeds.mean() / max(M.joint_speed(F.eval_positions(ref)).mean(), 1e-9))


def parse_models(specs: list[str]) -> dict[str, Path]:
    out = {}
    for s in specs:
        fold, sep, path = s.partition("=")
        if not sep or not path:
            raise CVError(f"--model {s}: expected FOLD=FILE (folds: {', '.join(folds.FOLDS)})")
        try:
            folds.held_out(fold)
        except ValueError as e:
            raise CVError(f"--model {s}: {e}") from None
        if fold in out:
            raise CVError(f"--model {s}: fold {fold} given twice")
        if not Path(path).is_file():
            raise CVError(f"--model {s}: {path}: no such file")
        out[fold] = Path(path)
    return out


def check_model(fold: str, model: Path, registry: dict | None = None) -> dict:
    """The provenance record of a fold's model; CVError when it saw a held-out take or cannot tell."""
    held = folds.held_out(fold)
    seen, how = provenance.seen_takes(model, registry)
    if seen is None:
        raise CVError(f"fold {fold}: {model}: refused, its training takes are not known ({how})")
    overlap = sorted(seen & held)
    if overlap:
        raise CVError(f"fold {fold}: {model}: refused, it trained on held-out take(s) {', '.join(overlap)} ({how})")
    return {"model": str(model), "sha256": provenance.sha256(model), "held_out": sorted(held),
            "trained_on": sorted(seen), "known_from": how}


def fold_corpus(fold: str, folder: Path, src: Path):
    """The fold's paired takes (baselines and held-out speech): built from src when missing."""
    from . import corpus as C
    from .corpus_build import build
    held = folds.held_out(fold)
    path = folder / fold
    if not (path / "corpus.pkl").exists():
        if not src.is_dir():
            raise CVError(f"--data-src {src}: no such folder (the paired takes are read from it)")
        build([src], path, log=lambda *_: None, val_files=held, paired_only=True)
    c = C.load(str(path))
    got = {provenance.take_name(x.name) for x in c.val if x.audio is not None}
    trained = {provenance.take_name(x.name) for x in c.train if x.audio is not None}
    if got != set(held) or trained & held:
        raise CVError(f"{path}: holds out {sorted(got)}, not fold {fold}'s {sorted(held)}; delete it to rebuild")
    return c, path


def fold_library(fold: str, folder: Path, src: Path, motus_bin: str) -> Path:
    """The fold's motion library: every conversational take of src but the fold's held-out takes
    and their mirrors (`motus library build --exclude`), built once per fold. ZEGGS is never
    committed, so this is built from the data at run time, as a user who has it would."""
    import subprocess
    path = folder / fold / "library.safetensors"
    if path.exists():
        return path
    if not Path(motus_bin).exists():
        raise CVError(f"{motus_bin}: no motus binary (build it: make, or pass --motus-bin)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".part.safetensors")
    cmd = [motus_bin, "library", "build", "--data", str(src), "--out", str(tmp), "--quiet"]
    for take in sorted(folds.held_out(fold)):
        cmd += ["--exclude", take]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise CVError(f"fold {fold}: motus library build failed: {run.stderr.strip()[-300:]}")
    tmp.rename(path)
    return path


def parse_retrievals(specs: list[str]) -> list[str]:
    """'model' (the file's default), 'off', or MODE:STRENGTH (e.g. guide:0.5); normalised."""
    out = []
    for s in specs:
        if s in ("model", "off"):
            out.append(s)
            continue
        mode, sep, strength = s.partition(":")
        if mode not in ("inpaint", "guide", "init") or not sep:
            raise CVError(f"--retrieval {s}: expected model, off or MODE:STRENGTH with MODE inpaint, guide or init")
        try:
            v = float(strength)
        except ValueError:
            raise CVError(f"--retrieval {s}: strength {strength!r} is not a number") from None
        if not 0.0 < v <= 1.0:
            raise CVError(f"--retrieval {s}: strength outside (0, 1]")
        out.append(f"{mode}:{v:g}")
    return list(dict.fromkeys(out))


# Issue 32's bars, per speaker, on the mean over folds.
BARS = ("fgd", "beat_align", "speed", "diversity", "jerk", "hellinger")


def bars(m: dict) -> dict[str, bool]:
    """Which of issue 32's bars a mean row meets: FGD below the random clip's and nearest
    neighbour's; |BeatAlign - capture| below the random clip's; speed ratio 0.8-1.2; diversity at
    least 0.8x the capture's; jerk ratio at most 1.2; speed Hellinger below random's and NN's."""
    return {"fgd": m["fgd"] < min(m["fgd_random"], m["fgd_nn"]),
            "beat_align": abs(m["beat_align"] - m["beat_align_capture"]) < abs(m["beat_align_random"] - m["beat_align_capture"]),
            "speed": 0.8 <= m["speed_ratio"] <= 1.2,
            "diversity": m["diversity"] >= 0.8 * m["diversity_capture"],
            "jerk": m["jerk_ratio"] <= 1.2,
            "hellinger": m["speed_hellinger"] < min(m["speed_hellinger_random"], m["speed_hellinger_nn"])}


def floors(m: dict) -> dict[str, bool]:
    """A check beside the issue's bars: FGD below the constant training-mean pose's. A statue can
    score a low FGD on a still take (fold B's ZEGGS Neutral: 15.4, below every system), so FGD
    alone does not say the motion is right; the speed and diversity bars are what rule a statue
    out. Reported, not counted among the bars."""
    return {"fgd_below_mean_pose": m["fgd"] < m["fgd_mean_pose"]}


# The figures that live is to keep within 10 % of offline (issue 32), each with the way it gets
# worse: up (FGD, Hellinger), or away from the capture's (BeatAlign; the speed and jerk ratios from
# 1, diversity from the capture's, on a log scale: a jerk ratio of 0.17 is too smooth, not better).
AGREEMENT = (("fgd", "up"), ("beat_align", "capture"), ("speed_ratio", "ratio"), ("diversity", "ratio_capture"),
             ("jerk_ratio", "ratio"), ("speed_hellinger", "up"))


def _badness(m: dict, fig: str, how: str) -> float:
    v = m[fig]
    if how == "up":
        return v
    if how == "capture":
        return abs(v - m["beat_align_capture"])
    if how == "ratio":
        return abs(np.log(max(v, 1e-9)))
    return abs(np.log(max(v, 1e-9) / max(m["diversity_capture"], 1e-9)))


def agreement(tables: dict, tolerance: float = 0.10) -> dict:
    """Live against offline for each pair of tables with the same retrieval and low-pass setting
    ('model' pairs live's own low-pass with offline's): per speaker and figure, both values, the
    relative difference, whether it is within the tolerance, and, where not, whether live is the
    better or the worse of the two."""
    out = {}
    for key, live in tables.items():
        if live["mode"] != "live":
            continue
        off = tables.get(key.replace("live/", "offline/", 1))
        if off is None:
            continue
        per = {}
        for lm in live["mean"]:
            om = next((m for m in off["mean"] if m["speaker"] == lm["speaker"]), None)
            if om is None:
                continue
            figs = {}
            for fig, how in AGREEMENT:
                o, v = om[fig], lm[fig]
                rel = abs(v - o) / abs(o) if o else float("inf")
                within = bool(rel <= tolerance)
                figs[fig] = {"offline": o, "live": v, "relative": float(rel), "within": within,
                             **({} if within else {"live_is": "better" if _badness(lm, fig, how) < _badness(om, fig, how)
                                                   else "worse"})}
            per[lm["speaker"]] = figs
        out[key.split("/", 1)[1]] = {"tolerance": tolerance, "speakers": per,
                                     "within": sum(f["within"] for s in per.values() for f in s.values()),
                                     "worse": sum(f.get("live_is") == "worse" for s in per.values() for f in s.values()),
                                     "figures": sum(len(s) for s in per.values())}
    return out


def summarise(runs: list[dict]) -> dict:
    """Per (mode, smoothing): a row per fold and take (mean over seeds, model FGD's range), and the
    mean over folds per speaker."""
    tables = {}
    order = list(dict.fromkeys((r["mode"], r.get("retrieval", "model"), r["smooth"]) for r in runs))   # as asked for
    for key in order:
        sel = [r for r in runs if (r["mode"], r.get("retrieval", "model"), r["smooth"]) == key]
        rows = []
        for _, fold, take in sorted({(r["speaker"], r["fold"], r["take"]) for r in sel}):
            rs = [r for r in sel if (r["fold"], r["take"]) == (fold, take)]
            row = {"speaker": rs[0]["speaker"], "fold": fold, "take": take, "seeds": [r["seed"] for r in rs]}
            for col, system, metric in COLUMNS:
                if col in OPTIONAL and any(metric not in r["scores"].get(system, {}) for r in rs):
                    row[col] = float("nan")
                    continue
                row[col] = float(np.mean([r["scores"][system][metric] for r in rs]))
            fg = [r["scores"]["model"]["fgd"] for r in rs]
            row["fgd_min"], row["fgd_max"] = float(min(fg)), float(max(fg))
            if rs[0].get("live"):
                row["live_latency_p95_ms"] = float(np.max([r["live"]["latency_ms"]["p95"] for r in rs
                                                           if "p95" in r["live"].get("latency_ms", {})] or [np.nan]))
                row["live_deadline_misses"] = int(sum(r["live"].get("deadline_misses", 0) for r in rs))
            rows.append(row)
        means = []
        for speaker in sorted({r["speaker"] for r in rows}):
            rs = [r for r in rows if r["speaker"] == speaker]
            m = {"speaker": speaker, "folds": [r["fold"] for r in rs]}
            for col, _, _ in COLUMNS:
                m[col] = float(np.mean([r[col] for r in rs]))
            m["bars"] = bars(m)
            m["floors"] = floors(m)
            means.append(m)
        tables[f"{key[0]}/retrieval={key[1]}/smooth={key[2]}"] = {"mode": key[0], "retrieval": key[1], "smooth": key[2],
                                                                "rows": rows, "mean": means}
    return tables


def _fmt(v, digits: int = 2) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def markdown(result: dict) -> str:
    head = ("| speaker | fold (held out) | model FGD [seeds] | random | NN | mean pose | BeatAlign model | random | capture "
            "| speed (training takes) | follows model | random | NN | diversity (capture) | jerk | Hellinger model | random | NN |")
    out = [f"# Cross-validation (motus_train.cv): seeds {result['settings']['seeds']}"
           + (f", first {result['settings']['seconds']} s of each take" if result["settings"]["seconds"] else ""), ""]
    for fold, p in result["provenance"].items():
        out.append(f"- fold {fold}: {p['model']} (sha256 {p['sha256'][:12]}), held out {', '.join(p['held_out'])}; "
                   f"trained on none of them ({p['known_from']})")
    for name, t in result["tables"].items():
        out += ["", f"## {t['mode']}, retrieval {t.get('retrieval', 'model')}, output low-pass {t['smooth']}", "", head,
                "|" + "---|" * (head.count("|") - 1)]

        def line(r, label):
            return (f"| {r['speaker']} | {label} | {r['fgd']:.1f}" + (f" [{r['fgd_min']:.1f}–{r['fgd_max']:.1f}]" if "fgd_min" in r else "")
                    + f" | {r['fgd_random']:.1f} | {r['fgd_nn']:.1f} | {r['fgd_mean_pose']:.1f} | {r['beat_align']:.3f} | {r['beat_align_random']:.3f}"
                    f" | {r['beat_align_capture']:.3f} | {r['speed_ratio']:.2f} ({_fmt(r.get('speed_ratio_training'))})"
                    f" | {_fmt(r.get('speed_follow'))} | {_fmt(r.get('speed_follow_random'))} | {_fmt(r.get('speed_follow_nn'))}"
                    f" | {r['diversity']:.1f} ({r['diversity_capture']:.1f})"
                    f" | {r['jerk_ratio']:.2f} | {r['speed_hellinger']:.3f} | {r['speed_hellinger_random']:.3f}"
                    f" | {r['speed_hellinger_nn']:.3f} |")
        out += [line(r, f"{r['fold']} ({r['take']})") for r in t["rows"]]
        out += [line(m, "**mean over folds " + "+".join(m["folds"]) + "**") for m in t["mean"]]
        out += [""] + [f"- {m['speaker']}: {sum(m['bars'].values())} of {len(BARS)} bars met"
                       + (f" (not: {', '.join(k for k, v in m['bars'].items() if not v)})" if not all(m['bars'].values()) else "")
                       for m in t["mean"] if "bars" in m]
        out += [f"- {m['speaker']}: FGD above the constant mean pose's ({m['fgd']:.1f} against {m['fgd_mean_pose']:.1f}): "
                "on this take FGD alone would pass a statue" for m in t["mean"]
                if not m.get("floors", {}).get("fgd_below_mean_pose", True)]
        if any("live_deadline_misses" in r for r in t["rows"]):
            out += [""] + [f"- live, fold {r['fold']} {r['take']}: latency p95 {r['live_latency_p95_ms']:.0f} ms (worst seed), "
                           f"{r['live_deadline_misses']} deadline misses"
                           # a window that missed its deadline is not the model's motion: live held the pose
                           + (" (**not a measurement of the model: the machine could not keep real time**)"
                              if r["live_deadline_misses"] else "") for r in t["rows"]]
    for name, a in result.get("agreement", {}).items():
        out += ["", f"## live against offline, {name.replace('/', ', ')}: {a['within']} of {a['figures']} figures within "
                f"{a['tolerance']:.0%}, live worse on {a['worse']}", "",
                "| speaker | figure | offline | live | difference | |", "|---|---|---|---|---|---|"]
        for speaker, figs in a["speakers"].items():
            out += [f"| {speaker} | {fig} | {f['offline']:.3f} | {f['live']:.3f} | {f['relative']:.0%} | "
                    + ("within" if f["within"] else f"live {f['live_is']}") + " |" for fig, f in figs.items()]
    return "\n".join(out) + "\n"


def run_cv(models: dict[str, Path], seeds, smooths, modes, seconds: float, corpora: Path, src: Path,
           fgd: str, threads: int, motus_bin: str, log=print, retrievals=("model",)) -> dict:
    registry = provenance.registry()
    prov = {fold: check_model(fold, m, registry) for fold, m in sorted(models.items())}   # refuse before scoring
    runs = []
    for fold, model in sorted(models.items()):
        corpus, cpath = fold_corpus(fold, corpora, src)
        tempo = {c.name: training_capture_speed(corpus, c.name, seconds) for c in corpus.val
                 if c.audio is not None and "_mirror" not in c.name}
        library = fold_library(fold, corpora, src, motus_bin) if any(r != "off" for r in retrievals) else None
        for mode, rt, sm in ((m, r, x) for m in modes for r in retrievals for x in smooths):
            for seed in seeds:
                argv = ["--model", str(model), "--json", "-", "--seed", str(seed), "--threads", str(threads),
                        "--corpus", str(cpath), "--data-src", str(src), "--fgd", fgd, "--motus-bin", motus_bin]
                argv += [] if sm == "model" else ["--smooth", str(sm)]
                if rt == "off":
                    argv += ["--retrieval", "off"]
                elif rt != "model":
                    argv += ["--retrieval", rt.split(":")[0], "--retrieval-strength", rt.split(":")[1]]
                argv += ["--library", str(library)] if library else []
                argv += ["--live"] if mode == "live" else []
                args = E.build_parser().parse_args(argv)
                try:
                    net, stats, ae = E.prepare(args)
                    res = E.score_heldout(args, net, stats, ae, corpus, seconds)
                except E.EvalError as e:
                    raise CVError(f"fold {fold}: {e}") from None
                for take, r in res.items():
                    if take == "mean":
                        continue
                    clip = next(c for c in corpus.val if c.name == take)
                    speaker = corpus.identities[clip.identity]
                    scores = {s: r[s] for s in E.SYSTEMS}
                    scores["reference"] = r["reference"]
                    scores["training_capture"] = {"speed_ratio": tempo[take]}
                    runs.append({"fold": fold, "mode": mode, "retrieval": rt, "smooth": sm, "seed": seed, "take": take,
                                 "speaker": SPEAKERS.get(speaker, speaker), "scores": scores,
                                 **({"live": r["live"]} if "live" in r else {})})
                    log(f"fold {fold} {mode} retrieval={rt} smooth={sm} seed {seed} {take}: FGD {r['model']['fgd']:.1f} "
                        f"(random {r['random_clip']['fgd']:.1f}, NN {r['nearest_neighbour']['fgd']:.1f}), "
                        f"speed {r['model']['speed_ratio']:.2f}")
    return {"settings": {"folds": {f: sorted(folds.held_out(f)) for f in models}, "seeds": list(seeds),
                         "smooth": list(smooths), "modes": list(modes), "retrieval": list(retrievals),
                         "libraries": {f: str(corpora / f / "library.safetensors") for f in models}
                         if any(r != "off" for r in retrievals) else {}, "seconds": seconds,
                         "scorer": "motus_train.eval (evaluate_clip); offline: the engine's render path; "
                                   "live: motus live --realtime"},
            "provenance": prov, "runs": runs, "tables": (tables := summarise(runs)), "agreement": agreement(tables)}


def merge(results: list[dict], names: list[str] | None = None) -> dict:
    """Several CV results as one (folds or settings run apart, e.g. each fold on its own core):
    their runs side by side, summarised anew. They must agree on what was held out, on each fold's
    model and on --seconds, and no run may appear twice."""
    names = names or [f"result {i}" for i in range(len(results))]
    out = {"settings": {"folds": {}, "seeds": [], "smooth": [], "modes": [], "retrieval": [], "libraries": {},
                        "seconds": results[0]["settings"]["seconds"], "scorer": results[0]["settings"]["scorer"]},
           "provenance": {}, "runs": []}
    seen = set()
    for res, name in zip(results, names):
        st = res["settings"]
        if st["seconds"] != out["settings"]["seconds"]:
            raise CVError(f"{name}: scored the first {st['seconds']} s of each take, the others {out['settings']['seconds']}")
        for fold, held in st["folds"].items():
            if out["settings"]["folds"].setdefault(fold, held) != held:
                raise CVError(f"{name}: fold {fold} holds out {held}, another result {out['settings']['folds'][fold]}")
        for fold, p in res["provenance"].items():
            if out["provenance"].setdefault(fold, p)["sha256"] != p["sha256"]:
                raise CVError(f"{name}: fold {fold} was scored by another model ({p['sha256'][:12]})")
        for key in ("seeds", "smooth", "modes", "retrieval"):
            out["settings"][key] += [v for v in st[key] if v not in out["settings"][key]]
        out["settings"]["libraries"].update(st.get("libraries", {}))
        for r in res["runs"]:
            key = (r["fold"], r["mode"], r.get("retrieval", "model"), r["smooth"], r["seed"], r["take"])
            if key in seen:
                raise CVError(f"{name}: run {'/'.join(map(str, key))} is in another result too")
            seen.add(key)
            out["runs"].append(r)
    out["tables"] = summarise(out["runs"])
    out["agreement"] = agreement(out["tables"])
    return out


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["merge"]:
        return merge_main(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="python -m motus_train.cv merge A.json B.json --json cv.json: results run apart, as one")
    ap.add_argument("--model", action="append", required=True, metavar="FOLD=FILE",
                    help="the model that scores a fold (repeatable; folds: " + ", ".join(
                        f"{f} holds out {' and '.join(sorted(t))}" for f, t in folds.FOLDS.items()) + ")")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--smooth", nargs="+", default=["model", "0"],
                    help="output low-pass settings to score: 'model' (the file's) and/or a cutoff in Hz (0 = off)")
    ap.add_argument("--retrieval", nargs="+", default=["model"],
                    help="retrieval settings to score: 'model' (the file's default), 'off', or MODE:STRENGTH "
                         "(inpaint, guide or init, strength in (0, 1]); each fold retrieves from a library built "
                         "without its held-out takes (<corpora>/<fold>/library.safetensors)")
    ap.add_argument("--live", action="store_true", help="also score `motus live --realtime` (takes as long as the speech)")
    ap.add_argument("--live-only", action="store_true", help="score live only")
    ap.add_argument("--seconds", type=float, default=0.0, help="only the first SECONDS of each held-out take (0 = whole)")
    ap.add_argument("--corpora", default=str(DEFAULT_CORPORA),
                    help="folder of the folds' paired-take caches (built from --data-src when missing)")
    ap.add_argument("--data-src", default=str(E.DEFAULT_SRC))
    ap.add_argument("--fgd", default=str(E.DEFAULT_FGD))
    ap.add_argument("--motus-bin", default=native.motus_bin())
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", required=True)
    ap.add_argument("--markdown")
    args = ap.parse_args(argv)
    try:
        models = parse_models(args.model)
        smooths = []
        for s in args.smooth:
            if s != "model":
                try:
                    v = float(s)
                except ValueError:
                    raise CVError(f"--smooth {s}: expected 'model' or a cutoff in Hz") from None
                if not 0.0 <= v < 15.0:
                    raise CVError(f"--smooth {s}: outside [0, 15) Hz")
                s = f"{v:g}"
            smooths.append(s)
        if args.seconds < 0:
            raise CVError(f"--seconds {args.seconds}: expected >= 0")
        retrievals = parse_retrievals(args.retrieval)
        modes = ["live"] if args.live_only else ["offline"] + (["live"] if args.live else [])
        import torch
        torch.set_num_threads(args.threads)
        result = run_cv(models, args.seeds, smooths, modes, args.seconds, Path(args.corpora), Path(args.data_src),
                        args.fgd, args.threads, args.motus_bin, retrievals=retrievals)
    except CVError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return write_report(result, args.json, args.markdown)


def write_report(result: dict, json_path: str, markdown_path: str | None) -> int:
    """The result as JSON (and its tables as markdown, also printed)."""
    Path(json_path).parent.mkdir(parents=True, exist_ok=True)
    Path(json_path).write_text(json.dumps(E.finite_json(result), indent=1, allow_nan=False))
    text = markdown(result)
    if markdown_path:
        Path(markdown_path).write_text(text)
    print(text)
    return 0


def load_result(path) -> dict:
    """A CV result as written: an undefined figure is null in the file (strict JSON) and NaN again
    here, so that the tables summarise it as they did before it was written."""
    res = json.loads(Path(path).read_text())
    for r in res.get("runs", []):
        for figures in r.get("scores", {}).values():
            for k, v in figures.items():
                if v is None:
                    figures[k] = float("nan")
    return res


def merge_main(argv) -> int:
    ap = argparse.ArgumentParser(prog="python -m motus_train.cv merge",
                                 description="CV results run apart (each fold, or each setting, on its own) as one report")
    ap.add_argument("results", nargs="+", help="--json files of motus_train.cv")
    ap.add_argument("--json", required=True)
    ap.add_argument("--markdown")
    args = ap.parse_args(argv)
    try:
        loaded = []
        for f in args.results:
            try:
                loaded.append(load_result(f))
            except (OSError, ValueError) as e:
                raise CVError(f"{f}: not a CV result ({e})") from None
            if not {"settings", "provenance", "runs"} <= set(loaded[-1]):
                raise CVError(f"{f}: not a CV result (no settings, provenance and runs)")
        result = merge(loaded, args.results)
    except CVError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return write_report(result, args.json, args.markdown)


if __name__ == "__main__":
    sys.exit(main())
