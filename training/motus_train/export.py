"""Write / read the safetensors weights file the C++ runtime loads (layout: training/EXPORT.md).

python -m motus_train.export --random --out X.safetensors        random weights, default size
python -m motus_train.export --checkpoint ckpt.pt --out X.safetensors
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import save_file

from .config import EXPORT_FORMAT_VERSION, MotusConfig, default_config, paper_config, tiny_config
from .diffusion import Schedule
from .model import MMoFusion, count_params

REPO = Path(__file__).resolve().parents[2]


def skeleton_version() -> str:
    path = REPO / "assets" / "skeleton" / "canonical.json"
    try:
        return str(json.loads(path.read_text()).get("version", "unknown"))
    except (OSError, ValueError):
        return "unknown"


def features_version() -> str:
    try:
        from .native import load_native  # owned by AUDIO
        return str(load_native("features").VERSION)
    except Exception:
        return "unknown"


def identity_stats(cfg: MotusConfig) -> dict[str, np.ndarray]:
    return {"motion_mean": np.zeros(cfg.rep_dim, np.float32), "motion_std": np.ones(cfg.rep_dim, np.float32),
            "audio_mean": np.zeros(cfg.audio_dim, np.float32), "audio_std": np.ones(cfg.audio_dim, np.float32)}


def save(path: str | os.PathLike, model: MMoFusion, stats: dict[str, np.ndarray], info: dict | None = None,
         half: bool = False) -> None:
    """half: store the network's weights as float16 (half the file; the runtime widens them to
    float32 on load). The normalisation statistics and the noise schedule stay float32: the
    schedule's alphas_cumprod falls to ~1e-5, where float16 has little precision left."""
    cfg = model.cfg
    # The runtime refuses a file whose contract fields differ from its own (runtime/contract.h):
    # record what this checkout computes, and never write "unknown".
    if cfg.features_version == "unknown":
        cfg.features_version = features_version()
    if cfg.skeleton_version == "unknown":
        cfg.skeleton_version = skeleton_version()
    for field in ("features_version", "skeleton_version", "representation_version"):
        if getattr(cfg, field) == "unknown":
            raise ValueError(f"{path}: cannot export with {field} unknown (is the motus_features module built?)")
    dtype = torch.float16 if half else torch.float32
    tensors = {k: v.detach().to(dtype).contiguous().clone() for k, v in model.state_dict().items()}
    for k in ("motion_mean", "motion_std", "audio_mean", "audio_std"):
        arr = np.asarray(stats[k], np.float32)
        want = cfg.rep_dim if k.startswith("motion") else cfg.audio_dim
        if arr.shape != (want,):
            raise ValueError(f"{k} has shape {arr.shape}, expected ({want},)")
        if k.endswith("std") and not (arr > 0).all():
            raise ValueError(f"{k} must be positive")
        tensors[f"norm.{k}"] = torch.from_numpy(arr.copy())
    ac = Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s).alphas_cumprod
    tensors["schedule.alphas_cumprod"] = torch.from_numpy(ac.astype(np.float32))
    meta = {"motus.format_version": str(EXPORT_FORMAT_VERSION), "motus.config": cfg.to_json(),
            "motus.info": json.dumps(info or {}, sort_keys=True)}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(path), metadata=meta)


def load(path: str | os.PathLike) -> tuple[MMoFusion, dict[str, np.ndarray], dict]:
    """Returns (model in eval mode, normalisation stats, info). Refuses unknown format versions."""
    with safe_open(str(path), framework="pt") as f:
        meta = f.metadata() or {}
        version = meta.get("motus.format_version")
        if version != str(EXPORT_FORMAT_VERSION):
            raise ValueError(f"{path}: export format version {version!r}, this code reads {EXPORT_FORMAT_VERSION}")
        cfg = MotusConfig.from_dict(json.loads(meta["motus.config"]))
        tensors = {k: f.get_tensor(k).to(torch.float32) for k in f.keys()}   # F16 storage -> float32
    stats = {k[5:]: tensors.pop(k).numpy() for k in list(tensors) if k.startswith("norm.")}
    tensors.pop("schedule.alphas_cumprod")
    model = MMoFusion(cfg)
    model.load_state_dict(tensors, strict=True)
    model.eval()
    return model, stats, json.loads(meta.get("motus.info", "{}"))


def apply_defaults(cfg: MotusConfig, args) -> MotusConfig:
    """The runtime defaults given on the command line, written into cfg."""
    for field in ("guidance", "uncond", "smooth_hz", "live_smooth_hz", "offline_steps", "live_steps", "live_guidance", "retrieval",
                  "retrieval_strength"):
        if getattr(args, field) is not None:
            setattr(cfg, field, getattr(args, field))
    return cfg


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--random", action="store_true", help="random weights, identity normalisation")
    src.add_argument("--checkpoint", help="a training checkpoint (training/motus_train/train.py)")
    src.add_argument("--file", help="an exported model file: the same weights with the defaults below changed "
                                    "(how a default chosen by the cross-validation goes into a shipped file)")
    ap.add_argument("--size", choices=["default", "paper", "tiny"], default="default", help="with --random")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--half", action="store_true",
                    help="store the weights as float16 (for files that would pass ~25 MB; statistics stay float32)")
    ap.add_argument("--info-json", help="JSON object merged into motus.info (provenance of earlier phases)")
    ap.add_argument("--guidance", type=float, help="default guidance ω written into the config")
    ap.add_argument("--uncond", choices=["style", "speech"], help="default guidance ∅ pass written into the config")
    ap.add_argument("--smooth-hz", type=float, help="default output low-pass (Hz, 0 = none) written into the config")
    ap.add_argument("--live-smooth-hz", type=float,
                    help="default live output low-pass (Hz, 0 = none, < 0: --smooth-hz's) written into the config")
    ap.add_argument("--offline-steps", type=int, help="default offline DDIM steps written into the config")
    ap.add_argument("--live-steps", type=int, help="default live DDIM steps written into the config")
    ap.add_argument("--live-guidance", type=float, help="default live guidance ω written into the config (< 0: --guidance's)")
    ap.add_argument("--retrieval", choices=["off", "inpaint", "guide", "init"],
                    help="default retrieval-augmented sampling written into the config (docs/retrieval.md)")
    ap.add_argument("--retrieval-strength", type=float, help="default retrieval strength, (0, 1]")
    args = ap.parse_args(argv)
    if args.file:
        try:
            model, stats, info = load(args.file)
            with safe_open(str(args.file), framework="pt") as f:
                half = any(f.get_slice(k).get_dtype() == "F16" for k in f.keys())
        except (OSError, ValueError) as e:
            print(f"error: {args.file}: {e}", file=sys.stderr)
            return 1
        try:
            apply_defaults(model.cfg, args).validate()
        except ValueError as e:
            print(f"error: {args.file}: {e}", file=sys.stderr)
            return 1
        if "provenance" not in info:   # the weights' lineage is the source file's (the registry vouches by SHA-256)
            from . import provenance
            info["provenance"] = {"takes": [], "unrecorded": [{"role": "weights", "file": Path(args.file).name,
                                                               "sha256": provenance.sha256(args.file)}]}
        save(args.out, model, stats, info, half=half)
        print(f"wrote {args.out}: {count_params(model)} parameters, defaults from the command line")
        return 0
    if args.random:
        torch.manual_seed(args.seed)
        cfg = {"default": default_config, "paper": paper_config, "tiny": tiny_config}[args.size]()
        cfg.features_version, cfg.skeleton_version = features_version(), skeleton_version()
        model = MMoFusion(cfg)
        save(args.out, model, identity_stats(cfg), {"kind": "random", "seed": args.seed}, half=args.half)
    else:
        try:
            ckpt = torch.load(args.checkpoint, map_location="cpu", weights_only=False)
        except (OSError, RuntimeError) as e:
            print(f"error: {args.checkpoint}: cannot read checkpoint ({e})", file=sys.stderr)
            return 1
        cfg = MotusConfig.from_dict(ckpt["config"])
        try:
            apply_defaults(cfg, args).validate()
        except ValueError as e:
            print(f"error: {args.checkpoint}: {e}", file=sys.stderr)
            return 1
        model = MMoFusion(cfg)
        model.load_state_dict(ckpt.get("ema", ckpt["model"]))
        info = dict(ckpt.get("info", {}))
        if args.info_json:
            info.update(json.loads(Path(args.info_json).read_text()))
        save(args.out, model, ckpt["stats"], info, half=args.half)
    print(f"wrote {args.out}: {count_params(model)} parameters")
    return 0


if __name__ == "__main__":
    sys.exit(main())
