import numpy as np
import torch

from motus_train.config import tiny_config
from motus_train.diffusion import Schedule, guided, respaced_timesteps, sample
from motus_train.model import MMoFusion


def test_cosine_schedule_shape():
    ac = Schedule.cosine(1000).alphas_cumprod
    assert ac.shape == (1000,)
    assert np.all(np.diff(ac) < 0) and 0.999 < ac[0] < 1 and ac[-1] < 1e-6


def test_respacing():
    assert respaced_timesteps(1000, 1000) == list(range(1000))
    ts = respaced_timesteps(1000, 10)
    assert ts[0] == 0 and ts[-1] == 999 and len(ts) == 10


def test_samplers_recover_x0_from_an_oracle_denoiser():
    target = torch.randn(2, 9, 4)
    s = Schedule.cosine(1000)
    oracle = lambda x, t: target
    for kind, steps in (("ddim", 10), ("ddpm", 1000), ("ddpm", 20)):
        out = sample(oracle, target.shape, s, kind, steps, generator=torch.Generator().manual_seed(0))
        assert torch.allclose(out, target, atol=1e-5), kind


def test_ddim_deterministic_and_inpainting_clamp():
    s = Schedule.cosine(1000)
    known = torch.randn(1, 12, 4)
    cols = torch.zeros_like(known)
    cols[:, :4] = 1
    denoise = lambda x, t: 0.5 * x
    g = lambda: torch.Generator().manual_seed(1)
    a = sample(denoise, known.shape, s, "ddim", 8, generator=g(), known=known, known_cols=cols)
    b = sample(denoise, known.shape, s, "ddim", 8, generator=g(), known=known, known_cols=cols)
    assert torch.equal(a, b)
    assert torch.equal(a[:, :4], known[:, :4])
    assert not torch.allclose(a[:, 4:], known[:, 4:])


def test_guidance_mixes_cond_and_uncond():
    cfg = tiny_config()
    m = MMoFusion(cfg).eval()
    x = torch.randn(1, 10, cfg.rep_dim)
    t = torch.tensor([300])
    audio = torch.randn(1, 10, cfg.audio_dim)
    e, i = torch.tensor([1]), torch.tensor([2])
    with torch.no_grad():
        c = m(x, t, audio, e, i)
        u = m(x, t, audio, e, i, torch.zeros(1))
        g3 = guided(m, audio, e, i, 3.0)(x, t)
        g1 = guided(m, audio, e, i, 1.0)(x, t)
    assert torch.allclose(g3, u + 3.0 * (c - u), atol=1e-5)
    assert torch.allclose(g1, c, atol=1e-6)
