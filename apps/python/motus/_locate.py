"""Finds the compiled half of the package (motus._native) and the shipped model.

Installed (``pip install .``), both sit inside the package. Run from the source tree
(``apps/python`` on ``sys.path``), the module comes from a build folder: ``$MOTUS_BUILD``, else the
most recently built ``<repo>/build*/python/motus``, and the model from ``<repo>/assets/models``.
"""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
REPO = PACKAGE.parents[2]


def build_dirs() -> list[Path]:
    env = os.environ.get("MOTUS_BUILD")
    if env:
        return [Path(env) / "python" / "motus"]
    found = [d for d in REPO.glob("build*/python/motus") if any(d.glob("_native*.so"))]
    return sorted(found, key=lambda d: max(f.stat().st_mtime for f in d.glob("_native*.so")), reverse=True)


def model_candidates() -> list[Path]:
    return [
        PACKAGE / "share" / "motus" / "models" / "default.safetensors",  # inside the wheel
        REPO / "assets" / "models" / "default.safetensors",  # the source tree
    ]


def default_library_path() -> str:
    """``$MOTUS_LIBRARY``, else the motion library shipped with the package (as the CLI finds it)."""
    env = os.environ.get("MOTUS_LIBRARY")
    if env:
        if not Path(env).is_file():
            raise FileNotFoundError(f"{env}: library file not found (from $MOTUS_LIBRARY)")
        return env
    cands = [PACKAGE / "share" / "motus" / "library" / "beat2.safetensors", REPO / "assets" / "library" / "beat2.safetensors"]
    for c in cands:
        if c.is_file():
            return str(c)
    raise FileNotFoundError(f"no default library found (looked in {', '.join(map(str, cands))}); "
                            "set $MOTUS_LIBRARY or pass library=")


def default_model_path() -> str:
    """``$MOTUS_MODEL``, else the model shipped with the package (as the CLI finds it)."""
    env = os.environ.get("MOTUS_MODEL")
    if env:
        if not Path(env).is_file():
            raise FileNotFoundError(f"{env}: model file not found (from $MOTUS_MODEL)")
        return env
    for c in model_candidates():
        if c.is_file():
            return str(c)
    looked = ", ".join(str(c) for c in model_candidates())
    raise FileNotFoundError(f"no default model found (looked in {looked}); set $MOTUS_MODEL or pass path=")
