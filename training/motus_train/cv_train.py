"""Train the cross-validation's fold models (issue #32): the shipped lineage, condensed, retrained
from the LMM prior on a fold's split, one stage after the other, resumable at every checkpoint.

  nice -n 19 python -m motus_train.cv_train --fold B --fold A --out runs/cv --threads 2
  nice -n 19 python -m motus_train.cv_train --fold B --length full --out runs/cv_full --threads 2

Per fold, in <out>/<fold>/: corpus/ (corpus_build with the fold's takes held out), then the stages
of training/recipes/sd8.toml: lineage_ft (from the prior), lineage_gd (lineage_ft distilled),
sdA and sd8 (step distillation, as the shipped file's two rounds), each in <stage>/ckpt.pt with
its log beside it, exported to <stage>.safetensors; model.safetensors is the fold model (sd8's
export, with the shipped file's sampler and smoothing defaults). `--length full` trains lineage_ft and
lineage_gd for as many steps as the shipped lineage's fine-tuning and distillation took (the recipe's
lineage_ft_full and lineage_gd_full), where the default condenses them to about 40 %. At full length a fold
whose takes the shipped file never trained on (its registered provenance says so) is not trained again: the
shipped file is that fold's model, as it is the recipe run at full length on that split. Run again, it skips
what is done and resumes a stage from its last checkpoint (train saves every 100 steps). The prior is the
shipped lineage's own (git 551069a), which saw Bandai and CMU only, so it serves every fold.

With --score, each fold model is scored as it is done (motus_train.cv at the shipped defaults, offline and
live, seeds 0 1 2: <fold>/cv.json and cv.md), and once every fold given is scored, the folds are merged into
<out>/cv.json and <out>/cv.md: the CV of that recipe, with nothing left to run by hand.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from . import corpus_build, folds, native, provenance, recipe

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "assets" / "models" / "default.safetensors"
# What --score runs on each fold model: the card's lead table (the shipped sampler, retrieval and
# low-pass defaults carried in the file; offline and live; three seeds).
SCORE_ARGS = ["--seeds", "0", "1", "2", "--smooth", "model", "--retrieval", "model", "--live"]
PRIOR_REV = "551069a"   # the LMM pretraining the shipped lineage started from (training/HISTORY.md)
PRIOR_FILE = "assets/models/default.safetensors"
# The export flags of each stage's file, as the shipped lineage exported its own (training/HISTORY.md:
# ft11 at w 3.5 with uncond speech; the distilled ones at w 1; sd8 with the shipped file's smoothing
# and live defaults; live ω 1 and a 3 Hz live low-pass since HISTORY Part 9).
STAGES = (("lineage_ft", ["--guidance", "3.5", "--uncond", "speech"]),
          ("lineage_gd", ["--guidance", "1", "--uncond", "speech"]),
          ("sdA", ["--guidance", "1", "--uncond", "speech"]),
          ("sd8", ["--guidance", "1", "--uncond", "speech", "--smooth-hz", "4", "--live-steps", "8",
                   "--live-guidance", "1", "--live-smooth-hz", "3"]))
RECIPE = "sd8"
# The recipe stage each of the first two stages trains with, per --length.
LENGTHS = {"condensed": {"lineage_ft": "lineage_ft", "lineage_gd": "lineage_gd"},
           "full": {"lineage_ft": "lineage_ft_full", "lineage_gd": "lineage_gd_full"}}


def log(folder: Path, msg: str) -> None:
    line = f"{time.strftime('%Y-%m-%d %H:%M:%S')} {msg}"
    print(line, flush=True)
    with open(folder / "driver.log", "a") as f:
        f.write(line + "\n")


def prior(out: Path) -> Path:
    """The prior from git, checked against the registry's record of it."""
    p = out / "prior.safetensors"
    if not p.exists():
        blob = subprocess.run(["git", "-C", str(REPO), "show", f"{PRIOR_REV}:{PRIOR_FILE}"], capture_output=True)
        if blob.returncode != 0:
            raise SystemExit(f"error: git show {PRIOR_REV}:{PRIOR_FILE}: {blob.stderr.decode().strip()}")
        tmp = p.with_suffix(".part")
        tmp.write_bytes(blob.stdout)
        os.replace(tmp, p)
    entry = provenance.registry().get(provenance.sha256(p))
    if entry is None or entry["takes"]:
        raise SystemExit(f"error: {p}: not the registered fold-neutral prior (git {PRIOR_REV})")
    return p


def fold_corpus(src: list[Path], folder: Path, fold: str) -> Path:
    held = folds.held_out(fold)
    path = folder / "corpus"
    if not (path / "corpus.pkl").exists():
        log(folder, f"building the corpus with {sorted(held)} held out")
        corpus_build.build(src, path, log=lambda m: log(folder, m), val_files=held)
    from . import corpus
    c = corpus.load(str(path))
    paired_val = {provenance.take_name(x.name) for x in c.val if x.audio is not None}
    if paired_val != set(held) or provenance.corpus_takes(c) & held:
        raise SystemExit(f"error: {path}: its held-out paired takes are {sorted(paired_val)}, not fold {fold}'s "
                         f"{sorted(held)}; delete it to rebuild")
    return path


def ckpt_step(ckpt: Path) -> int:
    import torch
    return int(torch.load(ckpt, map_location="cpu", weights_only=False)["step"])


def run(cmd: list[str], folder: Path) -> None:
    log(folder, "run: " + " ".join(cmd))
    rc = subprocess.call(cmd, cwd=REPO / "training")
    if rc != 0:
        raise SystemExit(f"error: exit {rc}: {' '.join(cmd)}")


def stage(folder: Path, data: Path, name: str, export_flags: list[str], init: Path, teacher: Path | None,
          threads: int, max_steps: int = 0, recipe_stage: str | None = None) -> Path:
    """Train (or resume) one stage to its recipe's step count and export it; the exported file.
    `name` is its folder and file; `recipe_stage` the recipe stage it trains with (default: name)."""
    recipe_stage = recipe_stage or name
    target = int(recipe.read(recipe.locate(RECIPE), recipe_stage)["steps"])
    target = min(target, max_steps) if max_steps else target
    ckpt = folder / name / "ckpt.pt"
    exported = folder / f"{name}.safetensors"
    py = sys.executable
    common = ["--recipe", RECIPE, "--stage", recipe_stage, "--data", str(data), "--threads", str(threads)]
    done = ckpt_step(ckpt) if ckpt.exists() else 0
    if done < target:
        if ckpt.exists():
            run([py, "-m", "motus_train.train", "--resume", str(ckpt), *common, "--steps", str(target - done)], folder)
        else:
            extra = ["--distill", str(teacher)] if teacher else []
            run([py, "-m", "motus_train.train", *common, "--init", str(init), *extra, "--out", str(ckpt),
                 "--steps", str(target)], folder)
        if ckpt_step(ckpt) < target:
            raise SystemExit(f"error: {ckpt}: stopped before step {target}")
    if not exported.exists() or exported.stat().st_mtime < ckpt.stat().st_mtime:
        tmp = folder / f"{name}.part.safetensors"
        run([py, "-m", "motus_train.export", "--checkpoint", str(ckpt), "--out", str(tmp), *export_flags], folder)
        os.replace(tmp, exported)
    return exported


def shipped_holds_out(fold: str, shipped: Path = SHIPPED) -> bool:
    """Whether the shipped file's registered training takes leave all of the fold's held-out takes out."""
    seen, _ = provenance.seen_takes(shipped)
    return seen is not None and not (seen & folds.held_out(fold))


def train_fold(out: Path, src: list[Path], fold: str, threads: int, max_steps: int = 0,
               length: str = "condensed") -> Path:
    folder = out / fold
    folder.mkdir(parents=True, exist_ok=True)
    stages = LENGTHS[length]
    mark = folder / "length"
    if mark.exists() and mark.read_text().strip() != length:
        raise SystemExit(f"error: {folder}: trained with --length {mark.read_text().strip()}, not {length}; "
                         "use another --out")
    mark.write_text(length + "\n")
    if length == "full" and not max_steps and shipped_holds_out(fold):
        log(folder, f"fold {fold} model: {SHIPPED} (the shipped file never trained on {sorted(folds.held_out(fold))})")
        return SHIPPED
    data = fold_corpus(src, folder, fold)
    pre = prior(out)
    ft = stage(folder, data, "lineage_ft", STAGES[0][1], pre, None, threads, max_steps, stages["lineage_ft"])
    gd = stage(folder, data, "lineage_gd", STAGES[1][1], ft, ft, threads, max_steps, stages["lineage_gd"])
    sda = stage(folder, data, "sdA", STAGES[2][1], gd, gd, threads, max_steps)
    sd8 = stage(folder, data, "sd8", STAGES[3][1], sda, gd, threads, max_steps)
    model = folder / "model.safetensors"
    if not model.exists() or model.stat().st_mtime < sd8.stat().st_mtime:
        tmp = folder / "model.part"
        tmp.write_bytes(sd8.read_bytes())
        os.replace(tmp, model)
    log(folder, f"fold {fold} model: {model}")
    return model


def score_fold(out: Path, fold: str, model: Path, threads: int, motus_bin: str) -> Path:
    """<fold>/cv.json: the CV of one fold model; kept while it scored this very file with every
    figure the scorer now reports (a result from before a column existed is redone)."""
    from . import cv
    folder = out / fold
    result = folder / "cv.json"
    sha = provenance.sha256(model)
    if result.exists():
        try:
            res = cv.load_result(result)
            if res["provenance"][fold]["sha256"] == sha and all(metric in r["scores"].get(system, {})
                                                                 for r in res["runs"] for _, system, metric in cv.COLUMNS):
                return result
        except (OSError, ValueError, KeyError):
            pass
    tmp = folder / "cv.part.json"
    run([sys.executable, "-m", "motus_train.cv", "--model", f"{fold}={model}", *SCORE_ARGS, "--threads", str(threads),
         "--motus-bin", motus_bin, "--json", str(tmp), "--markdown", str(folder / "cv.md")], folder)
    os.replace(tmp, result)
    return result


def merge_folds(out: Path, results: list[Path]) -> Path:
    """<out>/cv.json and cv.md: the scored folds as one CV."""
    run([sys.executable, "-m", "motus_train.cv", "merge", *map(str, results), "--json", str(out / "cv.json"),
         "--markdown", str(out / "cv.md")], out)
    return out / "cv.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fold", action="append", choices=sorted(folds.FOLDS), required=True,
                    help="fold to train (repeatable: trained in the order given)")
    ap.add_argument("--out", default="runs/cv", help="folder of the fold runs (relative to training/)")
    ap.add_argument("--src", action="append", help="data root (default ../shared/data)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-steps", type=int, default=0,
                    help="cap every stage at this many steps: a smoke run of the whole chain (use another --out)")
    ap.add_argument("--length", choices=sorted(LENGTHS), default="condensed",
                    help="condensed (default: lineage_ft 6000 and lineage_gd 4000 steps) or full (the shipped "
                         "lineage's 14663 and 10330); one --out holds one length")
    ap.add_argument("--score", action="store_true",
                    help="score each fold model as it is done (<fold>/cv.json), and merge the folds (<out>/cv.json)")
    ap.add_argument("--motus-bin", default=native.motus_bin(),
                    help="with --score: the motus executable (default $MOTUS_BUILD/bin/motus, else build/bin/motus)")
    args = ap.parse_args(argv)
    out = (REPO / "training" / args.out) if not Path(args.out).is_absolute() else Path(args.out)
    src = [Path(p).resolve() for p in (args.src or [REPO.parent / "shared" / "data"])]
    for s in src:
        if not s.is_dir():
            print(f"error: --src {s}: no such folder", file=sys.stderr)
            return 1
    out.mkdir(parents=True, exist_ok=True)
    if args.score and not Path(args.motus_bin).exists():
        print(f"error: --motus-bin {args.motus_bin}: no motus binary (build it: make)", file=sys.stderr)
        return 1
    results = []
    for fold in args.fold:
        model = train_fold(out, src, fold, args.threads, args.max_steps, args.length)
        if args.score:
            results.append(score_fold(out, fold, model, args.threads, args.motus_bin))
    if len(results) > 1:
        merge_folds(out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
