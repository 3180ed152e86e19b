"""Recipe files (training/recipes/*.toml): their values reach train's arguments, the command line
wins over them, and a key or value train does not take is a one-line error naming the file."""
import json
from pathlib import Path

import pytest
import torch

from motus_train import recipe, train

SD8 = recipe.DIR / "sd8.toml"


def parse(argv):
    return recipe.parse_args(train.build_parser(), argv)


def test_the_shipped_recipe_reaches_the_arguments_stage_on_top_of_train():
    args = parse(["--recipe", str(SD8), "--stage", "sd8"])
    # [train]
    assert args.mirror_paired is True and args.gain_aug == 12.0 and args.w_pos == 0.5 and args.w_pvel == 2.0
    assert args.w_speed_cap == 10.0 and args.speed_cap_scope == "identity" and args.speed_cap_quantile == 0.99
    # [stages.sd8], and what it extends from [stages.sdA]
    assert (args.distill_guidance, args.steps, args.total_steps) == (1.3, 1300, 1500)
    assert (args.step_distill, args.step_distill_substeps, args.lr, args.warmup, args.prior_mix, args.tokens) == \
        (8, 3, 1e-4, 50, 0.1, 1800)
    assert args.phase == "finetune" and args.val_tail == 0.0     # gpu_run's stage is not applied
    plain = parse(["--recipe", "sd8"])                           # a name in training/recipes/; [train] only
    assert plain.recipe == str(SD8) and plain.gain_aug == 12.0 and plain.step_distill is None
    assert plain.steps == train.build_parser().get_default("steps")
    bare = parse([])
    assert bare.gain_aug == 0.0 and bare.mirror_paired is False   # no recipe: the parser's own defaults


def test_the_command_line_wins_over_the_recipe():
    args = parse(["--steps", "5", "--recipe", "sd8", "--stage", "sdA", "--w-vel", "0.3",
                  "--speed-cap-scope", "window"])
    assert (args.steps, args.w_vel, args.speed_cap_scope) == (5, 0.3, "window")
    assert args.total_steps == 2000 and args.w_acc == 0.1        # what was not given still comes from the file


def test_gpu_run_trains_with_the_recipes_gpu_run_stage():
    flags = recipe.argv(recipe.read(SD8, "gpu_run"))
    assert "--mirror-paired" in flags and flags[flags.index("--val-tail") + 1] == "0.2"
    assert flags[flags.index("--speed-cap-scope") + 1] == "identity"
    from motus_train import gpu_run
    assert gpu_run.RECIPE == SD8


def one_line_error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as e:
        train.main(argv)
    assert e.value.code != 0
    err = capsys.readouterr().err.strip()
    assert "\n" not in err, err
    return err


@pytest.mark.parametrize("text, names", [
    ('[train]\nw-vell = 1.0\n', ["w-vell"]),                      # a typo of --w-vel
    ('[train]\nw-vel = 1.0\n[stages.a]\nrecipe = "x"\n', ["recipe"]),
    ('[train]\nsteps = "many"\n', ["steps", "many"]),
    ('[train]\nmirror-paired = 1\n', ["mirror-paired", "switch"]),
    ('[train]\nspeed-cap-scope = "speaker"\n', ["speed-cap-scope", "speaker"]),
    ('[optimiser]\nlr = 1.0\n', ["optimiser"]),
    ('[train]\nlr = \n', ["not valid TOML"]),
])
def test_a_key_or_value_train_does_not_take_is_a_one_line_error_naming_file_and_key(tmp_path, capsys, text, names):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    err = one_line_error(capsys, ["--recipe", str(f), "--stage", "a"] if "stages.a" in text else ["--recipe", str(f)])
    assert str(f) in err and all(n in err for n in names), err


def test_an_unknown_stage_or_recipe_names_what_there_is(tmp_path, capsys):
    err = one_line_error(capsys, ["--recipe", "sd8", "--stage", "sd9"])
    assert str(SD8) in err and "sd9" in err and "sdA" in err and "gpu_run" in err
    err = one_line_error(capsys, ["--recipe", str(tmp_path / "none.toml")])
    assert "none.toml" in err
    loop = tmp_path / "loop.toml"
    loop.write_text('[stages.a]\nextends = "b"\n[stages.b]\nextends = "a"\n')
    assert "extends" in one_line_error(capsys, ["--recipe", str(loop), "--stage", "a"])
    with pytest.raises(SystemExit):
        parse(["--stage", "sd8"])                                 # a stage without a recipe


def test_training_from_a_recipe_records_it(tmp_path, synthetic_data):
    f = tmp_path / "mine.toml"
    f.write_text('[train]\nw-vel = 0.5\nmirror-paired = true\n\n[stages.short]\nphase = "finetune"\nsteps = 2\n'
                 'size = "tiny"\ntokens = 240\nmax-frames = 60\nwarmup = 1\neval-every = 100\n')
    out = tmp_path / "ck.pt"
    assert train.main(["--recipe", str(f), "--stage", "short", "--data", str(synthetic_data), "--device", "cpu",
                       "--out", str(out)]) == 0
    ck = torch.load(out, weights_only=False)
    assert ck["step"] == 2 and ck["config"]["d_model"] == 32
    assert ck["info"]["recipe_file"] == str(f) and ck["info"]["recipe_stage"] == "short"
    log = [json.loads(line) for line in out.with_suffix(".jsonl").read_text().splitlines()]
    assert [r["step"] for r in log if "loss" in r] == [1, 2]


def test_the_recipe_stages_are_the_flags_sd8_was_trained_with():
    # sd8's two rounds as they were run, flags written out (training/HISTORY.md, Part 4), against
    # the recipe's stages with the machine's paths and threads given on the command line
    F = ["--data", "runs/cache4", "--mirror-paired", "--speech-dropout", "0.1", "--gain-aug", "12", "--lr", "1e-4",
         "--warmup", "50", "--w-vel", "1.0", "--w-acc", "0.1", "--w-pos", "0.5", "--w-pvel", "2.0", "--prior-mix",
         "0.1", "--tokens", "1800", "--threads", "2", "--w-speed-cap", "10", "--speed-cap-scope", "identity",
         "--speed-cap-quantile", "0.99"]
    rounds = {"sdA": (["--init", "gd3.safetensors", "--distill-guidance", "1", "--out", "runs/sdA/ckpt.pt",
                       "--steps", "1000", "--total-steps", "2000"]),
              "sd8": (["--init", "runs/sdA_1k.safetensors", "--distill-guidance", "1.3", "--out", "runs/sdC/ckpt.pt",
                       "--steps", "1300", "--total-steps", "1500"])}
    for stage, own in rounds.items():
        init, out = own[own.index("--init") + 1], own[own.index("--out") + 1]
        ran = vars(parse(["--phase", "finetune", "--distill", "gd3.safetensors", "--step-distill", "8",
                          "--step-distill-substeps", "3", *own, *F]))
        from_recipe = vars(parse(["--recipe", "sd8", "--stage", stage, "--data", "runs/cache4", "--init", init,
                                  "--distill", "gd3.safetensors", "--out", out, "--threads", "2"]))
        assert {k: v for k, v in from_recipe.items() if k not in ("recipe", "stage")} == \
            {k: v for k, v in ran.items() if k not in ("recipe", "stage")}, stage


def test_the_fold_recipe_at_full_length_is_the_condensed_one_trained_as_long_as_the_lineage(tmp_path):
    from motus_train import cv_train
    for short, full, steps in (("lineage_ft", "lineage_ft_full", 14663), ("lineage_gd", "lineage_gd_full", 10330)):
        a, b = recipe.read(SD8, short), recipe.read(SD8, full)
        assert (b["steps"], b["total-steps"]) == (steps, steps)
        assert {k: v for k, v in a.items() if k not in ("steps", "total-steps")} == \
            {k: v for k, v in b.items() if k not in ("steps", "total-steps")}
        assert cv_train.LENGTHS["full"][short] == full and cv_train.LENGTHS["condensed"][short] == short
    # one --out holds one length: a fold folder trained condensed is not resumed at full length
    (tmp_path / "B").mkdir()
    (tmp_path / "B" / "length").write_text("condensed\n")
    with pytest.raises(SystemExit, match="trained with --length condensed, not full"):
        cv_train.train_fold(tmp_path, [tmp_path], "B", 1, length="full")


def test_at_full_length_a_fold_the_shipped_file_held_out_is_scored_with_it_not_retrained(tmp_path):
    from motus_train import cv_train
    # the real registry and the shipped file: its lineage held fold A's takes out and trained on fold B's
    assert cv_train.shipped_holds_out("A") and not cv_train.shipped_holds_out("B")
    assert cv_train.train_fold(tmp_path, [tmp_path], "A", 1, length="full") == cv_train.SHIPPED
    assert not (tmp_path / "A" / "corpus").exists()   # nothing was built or trained
    assert "never trained on" in (tmp_path / "A" / "driver.log").read_text()
    # condensed, fold A is retrained (here it goes for its corpus): the shipped file is not that recipe's model
    with pytest.raises(FileNotFoundError, match="no-data"):
        cv_train.train_fold(tmp_path / "c", [tmp_path / "no-data"], "A", 1, length="condensed")


def test_a_fold_is_scored_once_per_model_file(tmp_path, monkeypatch):
    from motus_train import cv_train, provenance
    ran = []
    monkeypatch.setattr(cv_train, "run", lambda cmd, folder: (ran.append(cmd),
                                                             Path(cmd[cmd.index("--json") + 1]).write_text("{}")))
    (tmp_path / "A").mkdir()
    model = cv_train.SHIPPED
    out = cv_train.score_fold(tmp_path, "A", model, 1, "motus")
    cmd = ran[-1]
    assert out == tmp_path / "A" / "cv.json" and out.exists()
    assert cmd[cmd.index("--model") + 1] == f"A={model}" and "--live" in cmd
    assert cmd[cmd.index("--seeds") + 1:cmd.index("--seeds") + 4] == ["0", "1", "2"]
    # a result that scored this very file is kept; one that scored another file is redone
    from motus_train import cv
    scores = {}
    for _, system, metric in cv.COLUMNS:
        scores.setdefault(system, {})[metric] = 1.0
    out.write_text(json.dumps({"provenance": {"A": {"sha256": provenance.sha256(model)}}, "runs": [{"scores": scores}]}))
    cv_train.score_fold(tmp_path, "A", model, 1, "motus")
    assert len(ran) == 1
    out.write_text(json.dumps({"provenance": {"A": {"sha256": "0" * 64}}, "runs": [{"scores": scores}]}))
    cv_train.score_fold(tmp_path, "A", model, 1, "motus")
    assert len(ran) == 2
    # ... and so is one from a scorer that lacked a column the CV now reports
    del scores["model"]["speed_follow"]
    out.write_text(json.dumps({"provenance": {"A": {"sha256": provenance.sha256(model)}}, "runs": [{"scores": scores}]}))
    cv_train.score_fold(tmp_path, "A", model, 1, "motus")
    assert len(ran) == 3
