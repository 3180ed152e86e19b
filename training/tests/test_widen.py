"""motus_train.widen: a k-times wider motion branch that computes what the narrow model computed."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from motus_train.config import default_config, tiny_config
from motus_train.export import identity_stats, load, save
from motus_train.model import MMoFusion, count_params, rotary
from motus_train.widen import check_same, widen

TRAINING = Path(__file__).resolve().parents[1]


def _random(cfg, seed):
    torch.manual_seed(seed)
    m = MMoFusion(cfg)
    with torch.no_grad():   # the detail path and empty tokens start as no-ops / tiny: make them matter
        for n, p in m.named_parameters():
            if n.startswith("detail_") or n.endswith("empty"):
                p.normal_(0, 0.3)
    return m.eval()


@pytest.mark.parametrize("k", [2, 3])
def test_widened_network_computes_the_same(k):
    narrow = _random(tiny_config(detail_taps=5), 1)
    wide = widen(narrow, k)
    c = wide.cfg
    assert (c.d_model, c.ffn, c.heads) == (k * narrow.cfg.d_model, k * narrow.cfg.ffn, k * narrow.cfg.heads)
    assert c.motion_rope_period == narrow.cfg.d_model
    assert (c.audio_width, c.audio_heads) == (narrow.cfg.audio_width, narrow.cfg.audio_heads)
    assert count_params(wide) > 2 * count_params(narrow)
    assert check_same(narrow, wide, frames=23, seed=4) < 1e-5


def test_widening_twice_keeps_the_first_period():
    narrow = _random(tiny_config(), 2)
    twice = widen(widen(narrow, 2), 2)
    assert twice.cfg.d_model == 4 * narrow.cfg.d_model
    assert twice.cfg.motion_rope_period == narrow.cfg.d_model
    assert check_same(narrow, twice) < 1e-5


def test_the_default_size_widens_to_the_papers_width():
    narrow = _random(default_config(), 3)
    wide = widen(narrow, 3)
    assert wide.cfg.d_model == 384 >= wide.cfg.rep_dim
    assert check_same(narrow, wide, frames=12) < 1e-4


def test_jitter_separates_the_copies_but_stays_close():
    narrow = _random(tiny_config(), 4)
    exact, jittered = widen(narrow, 2), widen(narrow, 2, jitter=0.01, seed=1)
    d = narrow.cfg.d_model
    w = jittered.motion_enc.layers[0].ff1.weight
    assert not torch.equal(w[:, :d], w[:, d:])                      # the copies now differ
    assert torch.equal(exact.motion_enc.layers[0].ff1.weight[:, :d], exact.motion_enc.layers[0].ff1.weight[:, d:])
    err = check_same(narrow, jittered)
    assert 1e-6 < err < 0.5


def test_rotary_period_repeats_the_frequencies():
    x = torch.randn(1, 9, 16)
    y = rotary(torch.cat([x, x], -1), 10000.0, period=16)
    torch.testing.assert_close(y[..., :16], rotary(x, 10000.0))
    torch.testing.assert_close(y[..., 16:], rotary(x, 10000.0))
    torch.testing.assert_close(rotary(x, 10000.0, period=16), rotary(x, 10000.0))   # period = width: plain
    assert not torch.allclose(rotary(torch.cat([x, x], -1), 10000.0)[..., 16:], rotary(x, 10000.0))


def test_a_bad_period_is_refused():
    with pytest.raises(ValueError, match="motion_rope_period"):
        tiny_config(motion_rope_period=12).validate()    # does not divide d_model 32
    with pytest.raises(ValueError, match="motion_rope_period"):
        tiny_config(motion_rope_period=3).validate()


def test_cli_writes_a_model_that_loads_and_trains_on(tmp_path):
    narrow = _random(tiny_config(), 5)
    src, dst = tmp_path / "narrow.safetensors", tmp_path / "wide.safetensors"
    stats = identity_stats(narrow.cfg)
    stats["motion_std"] = np.full(narrow.cfg.rep_dim, 1.5, np.float32)
    save(src, narrow, stats, {"version": "test"})
    r = subprocess.run([sys.executable, "-m", "motus_train.widen", "--model", str(src), "--out", str(dst),
                        "--factor", "2"], cwd=TRAINING, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    wide, stats2, info = load(dst)
    assert wide.cfg.d_model == 2 * narrow.cfg.d_model
    np.testing.assert_array_equal(stats2["motion_std"], stats["motion_std"])
    assert info["widened"]["from_d_model"] == narrow.cfg.d_model and info["widened"]["max_abs_diff"] < 1e-5
    assert check_same(narrow, wide) < 1e-5
    # the widened model is an ordinary model: one optimiser step moves it
    wide.train()
    opt = torch.optim.AdamW(wide.parameters(), lr=1e-3)
    g = torch.Generator().manual_seed(0)
    x = torch.randn(2, 20, wide.cfg.rep_dim, generator=g)
    a = torch.randn(2, 20, wide.cfg.audio_dim, generator=g)
    ids = torch.tensor([0, 1])
    before = wide.out.weight.detach().clone()
    loss = (wide(x, torch.tensor([10, 500]), a, ids, ids) - x).square().mean()
    loss.backward()
    opt.step()
    assert not torch.equal(before, wide.out.weight)


def test_cli_refuses_a_missing_model(tmp_path):
    r = subprocess.run([sys.executable, "-m", "motus_train.widen", "--model", str(tmp_path / "nope.safetensors"),
                        "--out", str(tmp_path / "o.safetensors")], cwd=TRAINING, capture_output=True, text=True)
    assert r.returncode == 1
    assert "nope.safetensors" in r.stderr and r.stderr.count("\n") == 1
