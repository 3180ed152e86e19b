"""The prepared GPU command on CPU with the tiny configuration: it pretrains and fine-tunes from
scratch, exports a model with the shipped model's sampler defaults, and a second call resumes its
checkpoint instead of starting over."""
import json

from motus_train import export, gpu_run


def test_gpu_run_trains_exports_and_resumes(tmp_path, synthetic_data):
    data = synthetic_data
    out = tmp_path / "run"
    args = ["--out", str(out), "--data", str(data), "--size", "tiny", "--from-scratch", "--device", "cpu",
            "--threads", "1", "--tokens", "240", "--max-frames", "60", "--minutes", "5", "--max-steps", "3",
            "--warmup", "1", "--eval-every", "2"]
    assert gpu_run.main(args) == 0
    assert (out / "pre.pt").exists() and (out / "ckpt.pt").exists()
    model, _, info = export.load(out / "model.safetensors")
    assert model.cfg.d_model == 32                       # the tiny configuration
    shipped, _, shipped_info = export.load(gpu_run.SHIPPED)
    # plain training from a guidance-distilled file gives a model that needs its teacher's ω again
    d = shipped_info.get("distill", {})
    total = d.get("total_guidance", d.get("guidance", 1.0))
    want = total if d else shipped.cfg.guidance
    # ... and, from a step-distilled file, its teacher's step counts: plain training leaves the student's grid
    want_steps = tuple(d["teacher_steps"]) if "steps" in d and "teacher_steps" in d else \
        (shipped.cfg.offline_steps, shipped.cfg.live_steps)
    assert model.cfg.guidance == want and (model.cfg.offline_steps, model.cfg.live_steps) == want_steps
    if shipped.cfg.live_guidance >= 0:   # the live weight was relative to the distilled file's ω 1
        assert abs(model.cfg.live_guidance - shipped.cfg.live_guidance * total) < 1e-3
    assert info["val_tail"] == 0.2 and info["tempo_aug"] == 0.1 and "gpu_run" in info["recipe"]
    steps = [json.loads(line)["step"] for line in (out / "ckpt.jsonl").read_text().splitlines() if "loss" in line]
    assert max(steps) == 3
    assert gpu_run.main(args) == 0                       # again: resumes ckpt.pt
    steps = [json.loads(line)["step"] for line in (out / "ckpt.jsonl").read_text().splitlines() if "loss" in line]
    assert max(steps) > 3


def test_gpu_run_keeps_a_step_distilled_students_own_step_counts(tmp_path, synthetic_data):
    # The shipped model's sampler defaults go into the export, except the step counts of a student
    # that learnt its own grid (train --step-distill): exporting 25 / 6 would sample it off that grid.
    from motus_train import train
    teacher_ck, teacher = tmp_path / "t.pt", tmp_path / "t.safetensors"
    tiny = ["--size", "tiny", "--data", str(synthetic_data), "--device", "cpu", "--tokens", "240", "--max-frames", "60"]
    assert train.main(["--phase", "finetune", "--out", str(teacher_ck), "--steps", "1", "--eval-every", "100",
                       "--log-file", str(tmp_path / "t.jsonl"), *tiny]) == 0
    assert export.main(["--checkpoint", str(teacher_ck), "--out", str(teacher), "--guidance", "1"]) == 0
    out = tmp_path / "sd"
    assert gpu_run.main(["--out", str(out), "--init", str(teacher), "--distill", str(teacher), "--step-distill", "2",
                         "--threads", "1", "--minutes", "5", "--max-steps", "2", "--eval-every", "100",
                         *[a for a in tiny if a != "tiny" and a != "--size"]]) == 0
    model, _, _ = export.load(out / "model.safetensors")
    shipped, _, _ = export.load(gpu_run.SHIPPED)
    assert (model.cfg.offline_steps, model.cfg.live_steps) == (2, 2) != (shipped.cfg.offline_steps, shipped.cfg.live_steps)
    assert model.cfg.smooth_hz == shipped.cfg.smooth_hz   # the other defaults still come from the shipped file


def test_gpu_run_widens_the_model_it_goes_on_from(tmp_path, synthetic_data):
    from motus_train import train
    from motus_train.widen import check_same
    base_ck, base = tmp_path / "b.pt", tmp_path / "b.safetensors"
    tiny = ["--data", str(synthetic_data), "--device", "cpu", "--tokens", "240", "--max-frames", "60"]
    assert train.main(["--phase", "finetune", "--size", "tiny", "--out", str(base_ck), "--steps", "1",
                       "--eval-every", "100", "--log-file", str(tmp_path / "b.jsonl"), *tiny]) == 0
    assert export.main(["--checkpoint", str(base_ck), "--out", str(base), "--guidance", "1"]) == 0
    out = tmp_path / "wide"
    assert gpu_run.main(["--out", str(out), "--init", str(base), "--widen", "2", "--widen-jitter", "0",
                         "--threads", "1", "--minutes", "5", "--max-steps", "2", "--eval-every", "100", *tiny]) == 0
    narrow, _, _ = export.load(base)
    grown, _, _ = export.load(out / "widened.safetensors")
    assert check_same(narrow, grown) < 1e-5                  # the start is the same function
    model, _, info = export.load(out / "model.safetensors")
    assert model.cfg.d_model == 2 * narrow.cfg.d_model and model.cfg.motion_rope_period == narrow.cfg.d_model
    assert info["widened"]["factor"] == 2
