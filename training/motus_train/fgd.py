"""The FGD motion autoencoder: 2 s windows of upper-body joint positions -> 32-d latent.

Joints: the 11 bones of spine and arms (Spine .. Left/RightHand), positions relative to the Hips
in the root heading frame, from the representation by forward kinematics on the canonical
skeleton, so every source (BEAT2, ZEGGS 9-joint, BVH) is measured on the same joints. Trained
on all available capture (motion-only and paired, training files only) by reconstruction (MSE).
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn

from . import representation as R
from . import skeleton as sk

WINDOW = 60
EVAL_BONES = ["Spine", "Chest", "UpperChest", "LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand",
              "RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand"]
LATENT = 32


def eval_positions(rep: np.ndarray) -> np.ndarray:
    """(T, REP_DIM) de-normalised rep -> (T, 11, 3) positions relative to the Hips (heading frame)."""
    s = sk.canonical()
    with torch.no_grad():
        p = R.torch_local_positions(torch.as_tensor(np.asarray(rep), dtype=torch.float32)).numpy()
    idx = [s.index(b) for b in EVAL_BONES]
    return p[:, idx] - p[:, :1]


def windows(pos: np.ndarray, stride: int = 15) -> np.ndarray:
    """(T, J, 3) -> (N, WINDOW, J*3) overlapping windows."""
    t = pos.shape[0]
    flat = pos.reshape(t, -1)
    starts = range(0, max(t - WINDOW, 0) + 1, stride)
    return np.stack([flat[s:s + WINDOW] for s in starts if s + WINDOW <= t]) if t >= WINDOW else np.zeros((0, WINDOW, flat.shape[1]))


class MotionAE(nn.Module):
    def __init__(self, dim: int = len(EVAL_BONES) * 3):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))
        self.enc = nn.Sequential(nn.Conv1d(dim, 64, 4, 2, 1), nn.GELU(), nn.Conv1d(64, 96, 4, 2, 1), nn.GELU(),
                                 nn.Conv1d(96, 96, 3, 1, 1), nn.GELU())
        self.to_latent = nn.Linear(96 * (WINDOW // 4), LATENT)
        self.dec = nn.Sequential(nn.Linear(LATENT, 256), nn.GELU(), nn.Linear(256, WINDOW * dim))
        self.dim = dim

    def encode(self, w: torch.Tensor) -> torch.Tensor:
        x = ((w - self.mean) / self.std).transpose(1, 2)
        return self.to_latent(self.enc(x).flatten(1))

    def forward(self, w: torch.Tensor) -> torch.Tensor:
        return self.dec(self.encode(w)).view(-1, WINDOW, self.dim) * self.std + self.mean


def train_autoencoder(win: np.ndarray, steps: int = 1500, seed: int = 0, log=print) -> MotionAE:
    torch.manual_seed(seed)
    ae = MotionAE(win.shape[-1])
    flat = win.reshape(-1, win.shape[-1])
    ae.mean.copy_(torch.as_tensor(flat.mean(0)))
    ae.std.copy_(torch.as_tensor(np.maximum(flat.std(0), 1e-3)))
    data = torch.as_tensor(win, dtype=torch.float32)
    opt = torch.optim.Adam(ae.parameters(), 1e-3)
    rng = np.random.default_rng(seed)
    for step in range(steps):
        b = data[rng.integers(0, len(data), 64)]
        loss = (((ae(b) - b) / ae.std) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if log and step % 500 == 0:
            log(f"fgd autoencoder step {step}: loss {float(loss):.4f}")
    return ae.eval()


def latents(ae: MotionAE, pos: np.ndarray, stride: int = 15) -> np.ndarray:
    w = windows(pos, stride)
    if len(w) == 0:
        return np.zeros((0, LATENT))
    with torch.no_grad():
        return ae.encode(torch.as_tensor(w, dtype=torch.float32)).numpy().astype(np.float64)


def save(ae: MotionAE, path) -> None:
    from safetensors.torch import save_file
    save_file({k: v.contiguous() for k, v in ae.state_dict().items()}, str(path),
              metadata={"motus.fgd_bones": ",".join(EVAL_BONES), "motus.fgd_window": str(WINDOW)})


def load(path) -> MotionAE:
    from safetensors.torch import load_file
    sd = load_file(str(path))
    ae = MotionAE(sd["mean"].shape[0])
    ae.load_state_dict(sd)
    return ae.eval()
