"""The train <-> runtime contract (runtime/contract.h): a model file recording other speech
features, another frame rate, representation or skeleton is refused by the runtime with one line
naming the field and both values; the exporter never writes "unknown"."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "training"))

from motus_train.config import tiny_config  # noqa: E402
from motus_train.export import identity_stats, save  # noqa: E402
from motus_train.model import MMoFusion  # noqa: E402
from motus_train.native import load_native  # noqa: E402

eng_mod = load_native("engine")
MOTUS = ROOT / "build" / "bin" / "motus"


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    cfg = tiny_config()
    path = tmp_path_factory.mktemp("contract") / "good.safetensors"
    save(path, MMoFusion(cfg), identity_stats(cfg))
    return path


def _with(path: Path, out: Path, **changes) -> Path:
    from safetensors import safe_open
    from safetensors.torch import save_file
    with safe_open(str(path), framework="pt") as f:
        meta = dict(f.metadata())
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    cfg = json.loads(meta["motus.config"])
    cfg.update(changes)
    meta["motus.config"] = json.dumps(cfg)
    save_file(tensors, str(out), metadata=meta)
    return out


def test_the_exporter_records_the_runtime_contract(good):
    eng_mod.Engine(str(good), 1)   # loads: the fields agree
    from safetensors import safe_open
    with safe_open(str(good), framework="pt") as f:
        cfg = json.loads(f.metadata()["motus.config"])
    assert cfg["features_version"] == str(load_native("features").VERSION)
    assert "unknown" not in (cfg["features_version"], cfg["skeleton_version"], cfg["representation_version"])


@pytest.mark.parametrize("field,value,words", [
    ("features_version", "2", "features_version is '2', this runtime needs '1'"),
    ("features_version", "unknown", "features_version is 'unknown'"),
    ("audio_dim", 120, "audio_dim is 120, this runtime needs 109"),
    ("fps", 60, "fps is 60, this runtime needs 30"),
    ("representation_version", "2", "representation_version is '2'"),
    ("skeleton_version", "7", "skeleton_version is '7'"),
])
def test_a_file_from_another_contract_is_refused_by_name(good, tmp_path, field, value, words):
    bad = _with(good, tmp_path / "other.safetensors", **{field: value})
    with pytest.raises(ValueError) as e:
        eng_mod.Engine(str(bad), 1)
    msg = str(e.value)
    assert words in msg and "other.safetensors" in msg and "\n" not in msg, msg
    # and the CLI says the same in one line, exit 1, before any work
    r = subprocess.run([str(MOTUS), "render", "--audio", str(ROOT / "assets/samples/beat2_scott_excerpt.wav"),
                        "--out-bvh", str(tmp_path / "x.bvh"), "--model", str(bad)], capture_output=True, text=True)
    assert r.returncode == 1 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.parametrize("period", [12, 3, -2])
def test_a_rotary_period_that_does_not_divide_the_width_is_refused(good, tmp_path, period):
    bad = _with(good, tmp_path / "period.safetensors", motion_rope_period=period)
    with pytest.raises(ValueError) as e:
        eng_mod.Engine(str(bad), 1)
    msg = str(e.value)
    assert "motion_rope_period" in msg and "period.safetensors" in msg and "\n" not in msg, msg


def test_weights_in_an_unsupported_dtype_are_refused_by_name(good, tmp_path):
    from safetensors import safe_open
    from safetensors.torch import save_file
    with safe_open(str(good), framework="pt") as f:
        meta = dict(f.metadata())
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    tensors["out.weight"] = tensors["out.weight"].to(torch.float64)
    bad = tmp_path / "f64.safetensors"
    save_file(tensors, str(bad), metadata=meta)
    with pytest.raises(ValueError) as e:
        eng_mod.Engine(str(bad), 1)
    msg = str(e.value)
    assert "out.weight" in msg and "F64" in msg and "f64.safetensors" in msg and "\n" not in msg, msg


def test_sampler_limits_agree_between_the_runtime_and_training():
    """One set of numbers on each side (runtime/model/sampler_limits.h, motus_train/limits.py),
    read live from the compiled runtime and from the Python module."""
    from motus_train import limits
    from motus_train.config import MotusConfig
    rt = eng_mod.sampler_limits()
    assert rt == {"min_steps": limits.MIN_STEPS, "max_steps": limits.MAX_STEPS, "max_guidance": limits.MAX_GUIDANCE,
                  "fallback_offline_steps": limits.FALLBACK_OFFLINE_STEPS,
                  "fallback_live_steps": limits.FALLBACK_LIVE_STEPS, "fallback_guidance": limits.FALLBACK_GUIDANCE,
                  "max_retrieval_strength": limits.MAX_RETRIEVAL_STRENGTH,
                  "fallback_retrieval_strength": limits.FALLBACK_RETRIEVAL_STRENGTH}
    c = MotusConfig.__dataclass_fields__
    assert c["offline_steps"].default == rt["fallback_offline_steps"] and c["guidance"].default == rt["fallback_guidance"]
