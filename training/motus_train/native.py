"""Loads the C++ runtime's pybind11 modules (motus_<name>) from a build directory, and names that
build's motus CLI (motus_bin).

Search order: $MOTUS_BUILD/python, then the most recently built <repo>/build*/python. Raises
ImportError naming the places it looked, so a missing build never passes silently.
"""
from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _candidates(name: str) -> list[Path]:
    env = os.environ.get("MOTUS_BUILD")
    if env:
        return [Path(env) / "python"]
    dirs = [d for d in REPO.glob("build*/python") if any(d.glob(f"motus_{name}*.so"))]
    return sorted(dirs, key=lambda d: max(f.stat().st_mtime for f in d.glob(f"motus_{name}*.so")), reverse=True)


def load_native(name: str):
    """Import and return the module motus_<name> built from apps/python/py_<name>.cpp."""
    mod_name = f"motus_{name}"
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    looked = _candidates(name)
    for d in looked:
        if any(d.glob(f"{mod_name}*.so")):
            sys.path.insert(0, str(d))
            try:
                return importlib.import_module(mod_name)
            finally:
                sys.path.remove(str(d))
    where = ", ".join(str(d) for d in looked) or f"{REPO}/build*/python"
    raise ImportError(f"{mod_name} not found (looked in {where}); build it: cmake --build build --target {mod_name}")


def motus_bin() -> str:
    """The motus CLI of the build the modules come from: $MOTUS_BUILD/bin/motus, else build/bin/motus."""
    env = os.environ.get("MOTUS_BUILD")
    return str(Path(env) / "bin" / "motus") if env else str(REPO / "build" / "bin" / "motus")
