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
    want = shipped_info["distill"]["guidance"] if "distill" in shipped_info else shipped.cfg.guidance
    assert model.cfg.guidance == want and model.cfg.live_steps == shipped.cfg.live_steps
    assert info["val_tail"] == 0.2 and info["tempo_aug"] == 0.1 and "gpu_run" in info["recipe"]
    steps = [json.loads(line)["step"] for line in (out / "ckpt.jsonl").read_text().splitlines() if "loss" in line]
    assert max(steps) == 3
    assert gpu_run.main(args) == 0                       # again: resumes ckpt.pt
    steps = [json.loads(line)["step"] for line in (out / "ckpt.jsonl").read_text().splitlines() if "loss" in line]
    assert max(steps) > 3
