"""Imports motus._native from inside the package, or from a build folder (see _locate)."""
from __future__ import annotations

import importlib
import importlib.util
import sys

from . import _locate


def load():
    try:
        return importlib.import_module("motus._native")
    except ImportError:
        pass
    for d in _locate.build_dirs():
        for so in d.glob("_native*.so"):
            spec = importlib.util.spec_from_file_location("motus._native", so)
            if spec and spec.loader:
                mod = importlib.util.module_from_spec(spec)
                sys.modules["motus._native"] = mod
                spec.loader.exec_module(mod)
                return mod
    where = ", ".join(str(d) for d in _locate.build_dirs()) or f"{_locate.REPO}/build*/python/motus"
    raise ImportError(f"motus._native not found (looked in {where}): install the package (pip install .) "
                      "or build the tree (make build)")


native = load()
