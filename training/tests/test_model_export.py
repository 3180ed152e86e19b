import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from motus_train.config import MotusConfig, paper_config, tiny_config
from motus_train.export import identity_stats, load, save
from motus_train.model import MMoFusion, count_params, flops_per_forward

TRAINING = Path(__file__).resolve().parents[1]


def inputs(cfg, b=2, t=17, seed=0):
    g = torch.Generator().manual_seed(seed)
    return dict(x_t=torch.randn(b, t, cfg.rep_dim, generator=g), t=torch.tensor([5, 700])[:b],
                audio=torch.randn(b, t, cfg.audio_dim, generator=g), emotion=torch.tensor([0, 1])[:b],
                identity=torch.tensor([1, 0])[:b])


def test_paper_size_matches_reference():
    cfg = paper_config()
    # REFERENCE.md: about 12 M parameters, 8.05 GFLOP per forward at T = 300
    assert 11e6 < count_params(MMoFusion(cfg)) < 13e6
    assert 7.0e9 < flops_per_forward(cfg, 300) < 9.0e9


def test_forward_shape_and_window_lengths():
    cfg = tiny_config()
    m = MMoFusion(cfg).eval()
    for t in (1, 30, 64):
        x = inputs(cfg, t=t)
        assert m(**x).shape == (2, t, cfg.rep_dim)


def test_export_load_round_trip(tmp_path):
    torch.manual_seed(3)
    cfg = tiny_config()
    m = MMoFusion(cfg).eval()
    stats = identity_stats(cfg)
    stats["motion_std"] = np.full(cfg.rep_dim, 2.0, np.float32)
    save(tmp_path / "m.safetensors", m, stats, {"note": "test"})
    m2, stats2, info = load(tmp_path / "m.safetensors")
    assert info == {"note": "test"}
    assert m2.cfg == cfg
    np.testing.assert_array_equal(stats2["motion_std"], stats["motion_std"])
    x = inputs(cfg)
    with torch.no_grad():
        assert torch.equal(m(**x), m2(**x))


def test_load_refuses_other_format_version(tmp_path):
    from safetensors.torch import save_file
    save_file({"a": torch.zeros(1)}, str(tmp_path / "bad.safetensors"), metadata={"motus.format_version": "99"})
    with pytest.raises(ValueError, match="format version"):
        load(tmp_path / "bad.safetensors")


def test_config_rejects_unknown_keys():
    d = tiny_config().to_dict()
    d["mystery"] = 1
    with pytest.raises(ValueError, match="unknown config keys"):
        MotusConfig.from_dict(d)


def test_random_export_cli(tmp_path):
    out = tmp_path / "r.safetensors"
    subprocess.run([sys.executable, "-m", "motus_train.export", "--random", "--size", "tiny", "--out", str(out)],
                   cwd=TRAINING, check=True, capture_output=True)
    m, _, info = load(out)
    assert info["kind"] == "random" and m.cfg.rep_dim > 0


def test_file_export_changes_only_the_defaults_it_is_given(tmp_path):
    """--file: a default chosen by the cross-validation goes into a shipped file; weights, stats
    and provenance stay, and the runtime reads the new default."""
    src, out = tmp_path / "r.safetensors", tmp_path / "d.safetensors"
    subprocess.run([sys.executable, "-m", "motus_train.export", "--random", "--size", "tiny", "--out", str(src)],
                   cwd=TRAINING, check=True, capture_output=True)
    r = subprocess.run([sys.executable, "-m", "motus_train.export", "--file", str(src), "--out", str(out),
                        "--retrieval", "guide", "--retrieval-strength", "0.4"], cwd=TRAINING, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    a, sa, ia = load(src)
    b, sb, ib = load(out)
    assert (a.cfg.retrieval, b.cfg.retrieval, b.cfg.retrieval_strength) == ("off", "guide", 0.4)
    # The lineage is the source's: recorded as its SHA-256, for the registry to vouch for.
    from motus_train import provenance
    assert ib == {**ia, "provenance": {"takes": [], "unrecorded": [
        {"role": "weights", "file": src.name, "sha256": provenance.sha256(src)}]}}
    for k, v in a.state_dict().items():
        assert torch.equal(v, b.state_dict()[k]), k
    assert all(np.array_equal(sa[k], sb[k]) for k in sa)
    bad = subprocess.run([sys.executable, "-m", "motus_train.export", "--file", str(src), "--out", str(tmp_path / "x"),
                          "--retrieval", "guide", "--retrieval-strength", "1.5"], cwd=TRAINING, capture_output=True, text=True)
    assert bad.returncode == 1 and "retrieval_strength" in bad.stderr and not (tmp_path / "x").exists()


def test_style_dropout_removes_style_only():
    cfg = tiny_config()
    m = MMoFusion(cfg).eval()
    x = inputs(cfg)
    keep0 = torch.zeros(2)
    with torch.no_grad():
        a = m(**x, style_keep=keep0)
        b = m(**{**x, "emotion": torch.tensor([2, 3]), "identity": torch.tensor([0, 1])}, style_keep=keep0)
        c = m(**x)
        d = m(**{**x, "emotion": torch.tensor([2, 3])})
        e = m(**{**x, "audio": x["audio"] + 1.0}, style_keep=keep0)
    assert torch.allclose(a, b, atol=1e-6)          # ∅ style: labels do not matter
    assert not torch.allclose(c, d, atol=1e-4)      # conditional: the emotion matters
    assert not torch.allclose(a, e, atol=1e-4)      # speech is never dropped by the style mask


def test_known_context_and_empty_tokens_change_output():
    cfg = tiny_config()
    m = MMoFusion(cfg).eval()
    x = inputs(cfg)
    b, t = 2, x["x_t"].shape[1]
    known = torch.randn(b, t, cfg.rep_dim)
    km = torch.zeros(b, t)
    km[:, :5] = 1
    vis = torch.ones(b, t, cfg.n_parts)
    with torch.no_grad():
        base = m(**x)
        assert torch.equal(base, m(**x, known=known, known_mask=torch.zeros(b, t), visible=vis))
        assert not torch.allclose(base, m(**x, known=known, known_mask=km))
        vis[:, :, 4] = 0
        assert not torch.allclose(base, m(**x, visible=vis))


def test_checkpoint_export_cli_exports_ema_with_guidance_and_provenance(tmp_path):
    torch.manual_seed(0)
    cfg = tiny_config()
    model, ema = MMoFusion(cfg), MMoFusion(cfg)
    ckpt = tmp_path / "c.pt"
    torch.save({"model": model.state_dict(), "ema": ema.state_dict(), "config": cfg.to_dict(),
                "stats": identity_stats(cfg), "info": {"step": 7}}, ckpt)
    extra = tmp_path / "info.json"
    extra.write_text('{"history": "earlier phases"}')
    out = tmp_path / "e.safetensors"
    subprocess.run([sys.executable, "-m", "motus_train.export", "--checkpoint", str(ckpt), "--out", str(out),
                    "--guidance", "1.5", "--info-json", str(extra)], cwd=TRAINING, check=True, capture_output=True)
    m, _, info = load(out)
    assert m.cfg.guidance == 1.5 and info == {"step": 7, "history": "earlier phases"}
    # the EMA weights are the ones exported, not the raw model's
    k = "out.weight"
    assert torch.equal(m.state_dict()[k], ema.state_dict()[k])
    assert not torch.equal(m.state_dict()[k], model.state_dict()[k])
