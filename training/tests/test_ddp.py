"""torchrun DDP on CPU (gloo): two processes train the tiny model on a synthetic corpus; the
replicas must stay identical, rank 0 alone writes the checkpoint, and the stop is taken together."""
import json
import pickle
import subprocess
import sys
from pathlib import Path

import torch

from motus_train import corpus

ROOT = Path(__file__).resolve().parents[1]


def run_torchrun(tmp_path, *extra):
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    with open(data / "corpus.pkl", "wb") as f:
        pickle.dump(corpus.synthetic(frames=120), f)
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
           "-m", "motus_train.train", "--phase", "finetune", "--size", "tiny", "--data", str(data),
           "--out", str(tmp_path / "ddp.pt"), "--log-file", str(tmp_path / "ddp.jsonl"), "--tokens", "240",
           "--max-frames", "60", "--warmup", "2", "--lr", "2e-3", "--eval-every", "5", "--device", "cpu", *extra]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_ddp_two_processes_stay_in_step(tmp_path):
    r = run_torchrun(tmp_path, "--steps", "12")
    assert r.returncode == 0, r.stderr[-3000:]
    recs = [json.loads(line) for line in (tmp_path / "ddp.jsonl").read_text().splitlines()]
    final = recs[-1]
    assert final["world"] == 2 and final["step"] == 12
    assert final["replica_spread"] == 0.0          # gradients were all-reduced every step
    assert len([x for x in recs if "loss" in x]) == 12   # only rank 0 logs
    ck = torch.load(tmp_path / "ddp.pt", map_location="cpu", weights_only=False)
    assert ck["info"]["world"] == 2 and ck["step"] == 12


def test_ddp_wall_clock_stop_is_collective(tmp_path):
    # --minutes 0.0001 expires on whichever rank looks first; both must leave the loop together
    r = run_torchrun(tmp_path, "--steps", "100000", "--minutes", "0.0001")
    assert r.returncode == 0, r.stderr[-3000:]
    final = json.loads((tmp_path / "ddp.jsonl").read_text().splitlines()[-1])
    assert final["world"] == 2 and final["step"] < 100000 and final["replica_spread"] == 0.0
