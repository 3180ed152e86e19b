"""Training recipes: TOML files of motus_train.train flags (training/recipes/), so the recipe a model
shipped with is one file that `train --recipe` and gpu_run both read, not a flag list copied
between them.

  [train]            flags every stage applies: a flag's name without its leading "--" (true for a switch)
  [stages.NAME]      one stage's flags on top (`train --recipe FILE --stage NAME`);
                     `extends = "OTHER"` starts from stage OTHER's

The file's values become the parser's defaults, so a flag given on the command line wins.
"""
from __future__ import annotations

import argparse
from pathlib import Path

try:
    import tomllib
except ImportError:   # Python < 3.11: the same parser as a package
    import tomli as tomllib

DIR = Path(__file__).resolve().parents[1] / "recipes"
_NOT_FLAGS = {"recipe", "stage", "help"}   # what a recipe may not set


class RecipeError(ValueError):
    """A recipe that cannot be applied; the message names the file and the problem."""


def locate(name: str) -> Path:
    """A recipe path as given, else training/recipes/NAME or NAME.toml."""
    p = Path(name)
    if p.is_file():
        return p
    for cand in (DIR / name, DIR / f"{name}.toml"):
        if "/" not in name and cand.is_file():
            return cand
    raise RecipeError(f"{name}: no such recipe file (nor {DIR / name}.toml)")


def read(path: Path, stage: str | None = None) -> dict:
    """The flags of [train], with [stages.<stage>] (and what it extends) on top, as written."""
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise RecipeError(f"{path}: cannot read it ({e.strerror or e})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise RecipeError(f"{path}: not valid TOML ({e})") from None
    for key in doc:
        if key not in ("train", "stages"):
            raise RecipeError(f"{path}: unknown table or key '{key}' (expected [train] and [stages.NAME])")
        if not isinstance(doc[key], dict):
            raise RecipeError(f"{path}: '{key}' must be a table")
    stages = doc.get("stages", {})
    for name, table in stages.items():
        if not isinstance(table, dict):
            raise RecipeError(f"{path}: stages.{name} must be a table")
    flags = dict(doc.get("train", {}))
    if stage is None:
        return flags
    chain, name = [], stage
    while name is not None:
        if name not in stages:
            known = ", ".join(stages) or "none"
            where = f"stage '{name}'" if name == stage else f"stages.{chain[-1]}: extends '{name}'"
            raise RecipeError(f"{path}: no {where} (stages: {known})")
        if name in chain:
            raise RecipeError(f"{path}: stages.{name} extends itself through {' -> '.join(chain)}")
        chain.append(name)
        name = stages[name].get("extends")
        if name is not None and not isinstance(name, str):
            raise RecipeError(f"{path}: stages.{chain[-1]}: extends must be a stage name")
    for name in reversed(chain):
        flags.update({k: v for k, v in stages[name].items() if k != "extends"})
    return flags


def _where(path: Path, key: str) -> str:
    return f"{path}: '{key}'"


def defaults(ap: argparse.ArgumentParser, flags: dict, path: Path) -> dict:
    """The recipe's flags as parser defaults (dest -> value), each checked as argparse would check
    it on the command line; an unknown key, a wrong type or a value outside a flag's choices is a
    RecipeError naming the file and the key."""
    actions = {s[2:]: a for a in ap._actions for s in a.option_strings if s.startswith("--")}
    out = {}
    for key, value in flags.items():
        action = actions.get(key)
        if action is None or key in _NOT_FLAGS:
            raise RecipeError(f"{_where(path, key)} is not a motus_train.train flag")
        if action.nargs == 0:                       # a switch (store_true)
            if not isinstance(value, bool):
                raise RecipeError(f"{_where(path, key)} is a switch: true or false, not {value!r}")
            out[action.dest] = value
            continue
        if isinstance(value, (bool, dict, list)):
            raise RecipeError(f"{_where(path, key)} takes one value, not {value!r}")
        try:
            v = (action.type or str)(str(value))
        except (TypeError, ValueError):
            kind = getattr(action.type, "__name__", "value")
            raise RecipeError(f"{_where(path, key)}: {value!r} is not a valid {kind}") from None
        if action.choices is not None and v not in action.choices:
            raise RecipeError(f"{_where(path, key)}: {value!r} is not one of {', '.join(map(str, action.choices))}")
        out[action.dest] = v
    return out


def argv(flags: dict) -> list[str]:
    """The same flags as command-line arguments (what gpu_run records beside its model)."""
    out = []
    for key, value in flags.items():
        if value is True:
            out.append(f"--{key}")
        elif value is not False:
            out += [f"--{key}", str(value)]
    return out


def parse_args(ap: argparse.ArgumentParser, argv_: list[str] | None) -> argparse.Namespace:
    """ap.parse_args, with --recipe FILE [--stage NAME] applied underneath the command line."""
    args = ap.parse_args(argv_)
    if getattr(args, "stage", None) and not args.recipe:
        ap.error("--stage needs --recipe FILE")
    if not getattr(args, "recipe", None):
        return args
    try:
        path = locate(args.recipe)
        ap.set_defaults(**defaults(ap, read(path, args.stage), path))
    except RecipeError as e:
        ap.exit(2, f"error: {e}\n")
    args = ap.parse_args(argv_)
    args.recipe = str(path)
    return args
