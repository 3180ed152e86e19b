"""The engine's bf16 path (AMX / AVX512_BF16) against the PyTorch twin in fp32, on the shipped
model. Skipped where the CPU has no AVX512_BF16; fp32 parity lives in test_engine_parity.py."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "training"))

from motus_train.export import load  # noqa: E402
from motus_train.native import load_native  # noqa: E402

eng_mod = load_native("engine")
SHIPPED = REPO / "assets" / "models" / "default.safetensors"
needs_bf16 = pytest.mark.skipif(not eng_mod.supports_precision("bf16"),
                                reason=f"no AVX512_BF16 on this CPU ({eng_mod.cpu_isa()})")


def _inputs(cfg, frames: int, batch: int = 2):
    g = torch.Generator().manual_seed(17)
    x = torch.randn(batch, frames, cfg.rep_dim, generator=g)
    a = torch.randn(batch, frames, cfg.audio_dim, generator=g)
    t = torch.randint(0, cfg.diffusion_steps, (batch,), generator=g)
    emo = torch.randint(0, len(cfg.emotions), (batch,), generator=g)
    ide = torch.randint(0, len(cfg.identities), (batch,), generator=g)
    keep = torch.tensor([1.0, 0.0])
    return x, t, a, emo, ide, keep


@needs_bf16
@pytest.mark.skipif(not SHIPPED.exists(), reason="assets/models/default.safetensors not shipped yet")
def test_bf16_forward_close_to_torch_fp32():
    model, _, _ = load(SHIPPED)
    x, t, a, emo, ide, keep = _inputs(model.cfg, 60)
    with torch.no_grad():
        ref = model(x, t, a, emo, ide, keep).numpy()
    eng = eng_mod.Engine(str(SHIPPED), 2)
    args = (x.numpy(), t.numpy().astype(np.float32), a.numpy(), emo.numpy().astype(np.int32),
            ide.numpy().astype(np.int32), keep.numpy())
    low = eng.forward(*args, precision="bf16")
    exact = eng.forward(*args, precision="fp32")
    d_low, d_exact = np.abs(low - ref).max(), np.abs(exact - ref).max()
    # Same bound as the C++ Bf16 test (bf16 weights: ~2^-9 relative rounding per product).
    assert np.isfinite(low).all()
    assert d_low <= 3e-2, d_low
    assert d_exact <= 1e-4, d_exact
    assert d_low > 10 * d_exact, "bf16 matched fp32 exactly: the bf16 kernels did not run"


@pytest.mark.skipif(not SHIPPED.exists(), reason="assets/models/default.safetensors not shipped yet")
def test_unknown_precision_is_rejected():
    eng = eng_mod.Engine(str(SHIPPED), 1)
    x, t, a, emo, ide, keep = _inputs(load(SHIPPED)[0].cfg, 5)
    with pytest.raises(ValueError, match="precision"):
        eng.forward(x.numpy(), t.numpy().astype(np.float32), a.numpy(), emo.numpy().astype(np.int32),
                    ide.numpy().astype(np.int32), keep.numpy(), precision="fp8")
