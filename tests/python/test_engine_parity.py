"""The C++ engine (motus_engine) against the PyTorch twin on the same weights and inputs.

Bounds from issue 5: max abs difference <= 1e-4 per forward, <= 1e-3 after full DDIM sampling
from the same starting noise; for a given seed the output does not depend on the thread count.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "training"))

from motus_train import diffusion  # noqa: E402
from motus_train.config import default_config, tiny_config  # noqa: E402
from motus_train.export import load, save  # noqa: E402
from motus_train.model import MMoFusion  # noqa: E402
from motus_train.native import load_native  # noqa: E402

eng_mod = load_native("engine")
SHIPPED = REPO / "assets" / "models" / "default.safetensors"


def _export(tmp: Path, cfg, seed: int) -> Path:
    """Random weights with non-trivial normalisation stats (so de-normalisation is exercised)."""
    torch.manual_seed(seed)
    model = MMoFusion(cfg)
    if cfg.detail_taps:   # the detail path starts as a no-op: give it weights that do something
        with torch.no_grad():
            for p in (model.detail_conv.weight, model.detail_conv.bias, model.detail_gain.weight, model.detail_gain.bias):
                p.normal_(0, 0.3)
    rng = np.random.default_rng(seed)
    stats = {"motion_mean": rng.normal(0, 1, cfg.rep_dim).astype(np.float32),
             "motion_std": rng.uniform(0.5, 2, cfg.rep_dim).astype(np.float32),
             "audio_mean": rng.normal(0, 1, cfg.audio_dim).astype(np.float32),
             "audio_std": rng.uniform(0.5, 2, cfg.audio_dim).astype(np.float32)}
    path = tmp / f"random_{seed}.safetensors"
    save(path, model, stats, {"kind": "random", "seed": seed})
    return path


@pytest.fixture(scope="module")
def default_file(tmp_path_factory) -> Path:
    return _export(tmp_path_factory.mktemp("engine"), default_config(), 3)


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory) -> Path:
    return _export(tmp_path_factory.mktemp("engine_tiny"), tiny_config(), 5)


@pytest.fixture(scope="module")
def tiny_v_file(tmp_path_factory) -> Path:
    return _export(tmp_path_factory.mktemp("engine_tiny_v"), tiny_config(prediction="v"), 6)


@pytest.fixture(scope="module")
def tiny_detail_file(tmp_path_factory) -> Path:
    return _export(tmp_path_factory.mktemp("engine_tiny_detail"), tiny_config(detail_taps=5), 8)


@pytest.fixture(scope="module")
def widened_file(tmp_path_factory) -> Path:
    """A tiny detail model widened 3x (motus_train.widen): 12 heads, rotary period of the narrow width."""
    from motus_train.widen import widen
    narrow_path = _export(tmp_path_factory.mktemp("engine_widened"), tiny_config(detail_taps=5), 9)
    narrow, stats, _ = load(narrow_path)
    path = narrow_path.with_name("widened.safetensors")
    save(path, widen(narrow, 3, jitter=0.05, seed=2), stats, {"kind": "widened"})
    return path


def _forward_pair(path: Path, frames: int, batch: int = 2, with_known: bool = False, threads: int = 2):
    model, _, _ = load(path)
    cfg = model.cfg
    g = torch.Generator().manual_seed(frames)
    x = torch.randn(batch, frames, cfg.rep_dim, generator=g)
    a = torch.randn(batch, frames, cfg.audio_dim, generator=g)
    t = torch.randint(0, cfg.diffusion_steps, (batch,), generator=g)
    emo = torch.randint(0, len(cfg.emotions), (batch,), generator=g)
    ide = torch.randint(0, len(cfg.identities), (batch,), generator=g)
    keep = torch.tensor([1.0, 0.0] * batch)[:batch]
    kn = km = None
    if with_known:
        kn = torch.randn(batch, frames, cfg.rep_dim, generator=g)
        km = (torch.rand(batch, frames, generator=g) > 0.5).float()
    with torch.no_grad():
        ref = model(x, t, a, emo, ide, keep, kn, km, raw=True).numpy()   # the network, as the graph
    eng = eng_mod.Engine(str(path), threads)
    out = eng.forward(x.numpy(), t.numpy().astype(np.float32), a.numpy(), emo.numpy().astype(np.int32),
                      ide.numpy().astype(np.int32), keep.numpy(),
                      None if kn is None else kn.numpy(), None if km is None else km.numpy())
    return out, ref


@pytest.mark.parametrize("frames", [1, 40, 300])
def test_forward_matches_torch(default_file, frames):
    out, ref = _forward_pair(default_file, frames)
    assert out.shape == ref.shape
    assert np.isfinite(out).all()
    assert np.abs(out - ref).max() <= 1e-4, np.abs(out - ref).max()


def test_forward_with_inpainting_context_matches_torch(default_file):
    out, ref = _forward_pair(default_file, 50, with_known=True)
    assert np.abs(out - ref).max() <= 1e-4


def test_tiny_model_forward(tiny_file):
    out, ref = _forward_pair(tiny_file, 30, batch=3, with_known=True, threads=3)
    assert np.abs(out - ref).max() <= 1e-4


def test_half_precision_storage(tmp_path, widened_file):
    # export --half: the weights stored as F16 (half the bytes), read back by both sides as float32
    model, stats, _ = load(widened_file)
    half = tmp_path / "half.safetensors"
    save(half, model, stats, {"kind": "half"}, half=True)
    assert half.stat().st_size < 0.6 * widened_file.stat().st_size
    out, ref = _forward_pair(half, 30, with_known=True)
    assert np.abs(out - ref).max() <= 1e-4, np.abs(out - ref).max()
    full, _ = _forward_pair(widened_file, 30, with_known=True)
    assert 0 < np.abs(out - full).max() < 0.05 * np.abs(full).max()   # rounded, not a different network


def test_widened_model_forward(widened_file):
    # jittered, so the copies differ and a wrong head split or rotary period would show
    out, ref = _forward_pair(widened_file, 45, batch=2, with_known=True)
    assert load(widened_file)[0].cfg.motion_rope_period == tiny_config().d_model
    assert np.abs(out - ref).max() <= 1e-4, np.abs(out - ref).max()


@pytest.mark.skipif(not SHIPPED.exists(), reason="assets/models/default.safetensors not shipped yet")
def test_shipped_model_forward():
    out, ref = _forward_pair(SHIPPED, 60)
    assert np.abs(out - ref).max() <= 1e-4


def _torch_ddim(path: Path, feats: np.ndarray, emo, ide, x_T: np.ndarray, steps: int, guidance: float,
                as_x0: bool = False):
    model, stats, _ = load(path)
    cfg = model.cfg
    if as_x0:   # read the network's output as x0 whatever the file says
        cfg.prediction = "x0"
    audio = torch.from_numpy((feats - stats["audio_mean"]) / stats["audio_std"]).float()
    den = diffusion.guided(model, audio, torch.tensor(emo), torch.tensor(ide), guidance, uncond=cfg.uncond)
    sched = diffusion.Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s)
    x0 = diffusion.sample(den, x_T.shape, sched, "ddim", steps, x_T=torch.from_numpy(x_T)).numpy()
    return x0 * stats["motion_std"] + stats["motion_mean"]


@pytest.mark.parametrize("steps,guidance", [(10, 3.0), (4, 1.0)])
def test_ddim_sampling_matches_torch(default_file, steps, guidance):
    model, _, _ = load(default_file)
    cfg = model.cfg
    B, T = 2, 40
    rng = np.random.default_rng(7)
    feats = rng.normal(0, 1, (B, T, cfg.audio_dim)).astype(np.float32)
    x_T = rng.normal(0, 1, (B, T, cfg.rep_dim)).astype(np.float32)
    emo, ide = [1, 2], [0, 3]
    ref = _torch_ddim(default_file, feats, emo, ide, x_T, steps, guidance)
    eng = eng_mod.Engine(str(default_file), 2)
    out = eng.generate(feats, np.array(emo, np.int32), np.array(ide, np.int32), np.array([1, 2], np.uint64),
                       "ddim", steps, guidance, initial_noise=x_T)
    assert np.abs(out - ref).max() <= 1e-3, np.abs(out - ref).max()


def test_detail_path_matches_torch(tiny_detail_file):
    # Forward (with and without inpainting context, windows shorter than the taps too) and DDIM
    # sampling with guidance, on a tiny model whose detail path has random weights.
    for frames in (1, 3, 30):
        out, ref = _forward_pair(tiny_detail_file, frames, batch=2, with_known=frames > 1)
        assert np.abs(out - ref).max() <= 1e-4, (frames, np.abs(out - ref).max())
    model, _, _ = load(tiny_detail_file)
    assert model.cfg.detail_taps == 5
    cfg = model.cfg
    rng = np.random.default_rng(11)
    feats = rng.normal(0, 1, (2, 30, cfg.audio_dim)).astype(np.float32)
    x_T = rng.normal(0, 1, (2, 30, cfg.rep_dim)).astype(np.float32)
    ref = _torch_ddim(tiny_detail_file, feats, [0, 1], [1, 0], x_T, 8, 2.5)
    eng = eng_mod.Engine(str(tiny_detail_file), 2)
    out = eng.generate(feats, np.array([0, 1], np.int32), np.array([1, 0], np.int32), np.array([1, 2], np.uint64),
                       "ddim", 8, 2.5, initial_noise=x_T)
    assert np.abs(out - ref).max() <= 1e-3, np.abs(out - ref).max()
    # and the path is not a no-op here: with its gains zeroed the network's output moves
    out30, ref30 = _forward_pair(tiny_detail_file, 30, batch=2)
    g = torch.Generator().manual_seed(30)
    x = torch.randn(2, 30, cfg.rep_dim, generator=g)
    with torch.no_grad():
        model.detail_gain.weight.zero_()
        model.detail_gain.bias.zero_()
        a = torch.randn(2, 30, cfg.audio_dim, generator=g)
        t = torch.randint(0, cfg.diffusion_steps, (2,), generator=g)
        emo = torch.randint(0, len(cfg.emotions), (2,), generator=g)
        ide = torch.randint(0, len(cfg.identities), (2,), generator=g)
        plain = model(x, t, a, emo, ide, torch.tensor([1.0, 0.0]), raw=True).numpy()
    assert np.abs(plain - ref30).max() > 1e-2


def test_v_prediction_model_matches_torch(tiny_v_file):
    model, _, _ = load(tiny_v_file)
    assert model.cfg.prediction == "v"
    out, ref = _forward_pair(tiny_v_file, 30, batch=2)
    assert np.abs(out - ref).max() <= 1e-4
    B, T = 2, 30
    rng = np.random.default_rng(9)
    feats = rng.normal(0, 1, (B, T, model.cfg.audio_dim)).astype(np.float32)
    x_T = rng.normal(0, 1, (B, T, model.cfg.rep_dim)).astype(np.float32)
    emo, ide = [0, 1], [1, 0]
    ref = _torch_ddim(tiny_v_file, feats, emo, ide, x_T, 8, 3.0)
    eng = eng_mod.Engine(str(tiny_v_file), 2)
    out = eng.generate(feats, np.array(emo, np.int32), np.array(ide, np.int32), np.array([1, 2], np.uint64),
                       "ddim", 8, 3.0, initial_noise=x_T)
    assert np.abs(out - ref).max() <= 1e-3, np.abs(out - ref).max()
    # the same weights read as an x0 network sample something else: the engine did convert v
    as_x0 = _torch_ddim(tiny_v_file, feats, emo, ide, x_T, 8, 3.0, as_x0=True)
    assert np.abs(out - as_x0).max() > 0.1


def test_speech_dropping_guidance_matches_torch(tiny_file, tmp_path):
    """uncond "speech": the unconditional pass reads audio_empty instead of the speech."""
    model, _, _ = load(tiny_file)
    B, T = 2, 24
    rng = np.random.default_rng(4)
    feats = rng.normal(0, 1, (B, T, model.cfg.audio_dim)).astype(np.float32)
    x_T = rng.normal(0, 1, (B, T, model.cfg.rep_dim)).astype(np.float32)
    with torch.no_grad():   # a visible audio_empty (random init is ~0.02) so the two passes differ
        model.audio_empty.copy_(torch.randn(model.audio_empty.shape) * 3)
    _, stats, _ = load(tiny_file)
    model.cfg.uncond = "speech"
    path = tmp_path / "speech_uncond.safetensors"
    save(path, model, stats, {"kind": "random"})
    eng = eng_mod.Engine(str(path), 2)
    args = (feats, np.array([0, 1], np.int32), np.array([1, 0], np.int32), np.array([1, 2], np.uint64), "ddim", 6, 3.0)
    out = eng.generate(*args, initial_noise=x_T)
    ref = _torch_ddim(path, feats, [0, 1], [1, 0], x_T, 6, 3.0)
    assert np.abs(out - ref).max() <= 1e-3, np.abs(out - ref).max()
    style_only = eng.generate(*args, initial_noise=x_T, uncond="style")   # the setting overrides the file
    assert np.abs(out - style_only).max() > 1e-2
    with pytest.raises(ValueError, match="unknown uncond"):
        eng.generate(*args, uncond="noise")


def test_output_independent_of_thread_count(tiny_file):
    rng = np.random.default_rng(1)
    feats = rng.normal(0, 1, (3, 45, 109)).astype(np.float32)
    args = (feats, np.array([0, 1, 2], np.int32), np.array([1, 0, 2], np.int32), np.array([11, 12, 13], np.uint64))
    outs = {}
    for threads in (1, 2, 3):
        eng = eng_mod.Engine(str(tiny_file), threads)
        outs[threads] = (eng.generate(*args, "ddim", 8, 3.0), eng.generate(*args, "ddpm", 20, 2.0))
    for threads in (2, 3):
        assert np.array_equal(outs[1][0], outs[threads][0])
        assert np.array_equal(outs[1][1], outs[threads][1])
    # Seeds matter: different windows (different seeds) differ.
    assert not np.array_equal(outs[1][0][0], outs[1][0][1])


def test_inpainting_clamps_known_frames(tiny_file):
    eng = eng_mod.Engine(str(tiny_file), 2)
    rng = np.random.default_rng(2)
    T, D = 60, eng.rep_dim
    feats = rng.normal(0, 1, (1, T, 109)).astype(np.float32)
    known = rng.normal(0, 1, (1, T, D)).astype(np.float32)
    mask = np.zeros((1, T), np.uint8)
    mask[0, :20] = 1  # continuation: the first 20 frames come from the previous window
    mask[0, -5:] = 1  # in-betweening: a target pose at the end
    args = (feats, np.array([0], np.int32), np.array([0], np.int32), np.array([5], np.uint64))
    free = eng.generate(*args, "ddim", 10, 3.0)
    out = eng.generate(*args, "ddim", 10, 3.0, known=known, known_mask=mask)
    assert np.array_equal(out[0, mask[0] == 1], known[0, mask[0] == 1])
    assert not np.allclose(out[0, 20:-5], free[0, 20:-5])  # the context changed the free frames


def test_schedule_and_steps_golden():
    ac = np.array(eng_mod.cosine_alphas_cumprod(1000, 0.008))
    assert np.allclose(ac, diffusion.cosine_alphas_cumprod(1000, 0.008), rtol=0, atol=1e-15)
    for n in (1, 2, 7, 10, 25, 50, 333, 999, 1000):
        assert eng_mod.respaced_timesteps(1000, n) == diffusion.respaced_timesteps(1000, n)
    with pytest.raises(ValueError):
        eng_mod.respaced_timesteps(1000, 0)
    rng = np.random.default_rng(3)
    x_t, x0, z = (rng.normal(0, 1, 1000).astype(np.float32) for _ in range(3))
    for t, tp in ((999, 940), (500, 480), (20, 0)):
        ab, abp = float(ac[t]), float(ac[tp])
        # The PyTorch sampler's step, written out exactly as in diffusion.sample.
        xt_, x0_, z_ = map(torch.from_numpy, (x_t, x0, z))
        eps = (xt_ - math.sqrt(ab) * x0_) / math.sqrt(1 - ab)
        ref_ddim = (math.sqrt(abp) * x0_ + math.sqrt(max(1 - abp, 0.0)) * eps).numpy()
        beta = 1 - ab / abp
        ref_ddpm = (math.sqrt(abp) * beta / (1 - ab) * x0_ + math.sqrt(1 - beta) * (1 - abp) / (1 - ab) * xt_
                    + math.sqrt(beta * (1 - abp) / (1 - ab)) * z_).numpy()
        assert np.abs(eng_mod.ddim_step(x_t, x0, ab, abp) - ref_ddim).max() <= 1e-5
        assert np.abs(eng_mod.ddpm_step(x_t, x0, z, ab, abp) - ref_ddpm).max() <= 1e-5


def test_noise_is_standard_normal_and_seeded():
    a = np.asarray(eng_mod.gaussian_noise(1, 0, 200001))
    assert abs(a.mean()) < 0.01 and abs(a.std() - 1) < 0.01
    assert np.array_equal(a[:100], np.asarray(eng_mod.gaussian_noise(1, 0, 100)))
    assert not np.array_equal(a[:100], np.asarray(eng_mod.gaussian_noise(2, 0, 100)))


def test_bad_model_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all")
    with pytest.raises(ValueError, match="bad.safetensors"):
        eng_mod.Engine(str(bad), 1)


def test_unknown_prediction_is_refused(tiny_v_file, tmp_path):
    import json
    from safetensors import safe_open
    from safetensors.torch import save_file
    with safe_open(str(tiny_v_file), "pt") as f:
        meta = dict(f.metadata())
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    cfg = json.loads(meta["motus.config"])
    cfg["prediction"] = "eps"
    meta["motus.config"] = json.dumps(cfg)
    bad = tmp_path / "eps.safetensors"
    save_file(tensors, str(bad), metadata=meta)
    with pytest.raises(ValueError, match="unsupported prediction 'eps'"):
        eng_mod.Engine(str(bad), 1)


@pytest.mark.parametrize("field,value", [("smooth_hz", 15.0), ("smooth_hz", -1.0), ("live_smooth_hz", 15.0), ("detail_taps", 4),
                                         ("detail_taps", 33)])
def test_engine_refuses_out_of_range_config(tiny_file, tmp_path, field, value):
    # The runtime checks the file's config itself (a file need not come from this exporter).
    import json
    from safetensors import safe_open
    from safetensors.torch import save_file
    with safe_open(str(tiny_file), framework="pt") as f:
        meta = dict(f.metadata())
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    cfg = json.loads(meta["motus.config"])
    cfg[field] = value
    meta["motus.config"] = json.dumps(cfg)
    bad = tmp_path / "bad.safetensors"
    save_file(tensors, str(bad), metadata=meta)
    with pytest.raises(Exception, match=field) as e:
        eng_mod.Engine(str(bad), 1)
    assert "bad.safetensors" in str(e.value) and "\n" not in str(e.value)
