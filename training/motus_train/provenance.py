"""Which takes a model has seen in training, so that a cross-validation fold can refuse a model
that trained on the take it is scored on (issue #32).

`train` records it in every checkpoint's info (and so in the exported file's `motus.info`, key
`provenance`): the takes of every speaker that has speech in the corpus (the paired speakers; the
motion-only capture of other sources is not listed), united with what its --init / --resume
checkpoint and its distillation teacher recorded. An ancestor that recorded nothing is listed
under `unrecorded` by its SHA-256, and only the registry beside this file
(provenance_registry.json: files trained before the record existed, with the evidence for each)
can vouch for it. A file that is neither recorded nor registered has an unknown lineage, and
`seen_takes` says so (None) instead of guessing.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

REGISTRY = Path(__file__).with_name("provenance_registry.json")


def take_name(name: str) -> str:
    """The take a clip comes from: its mirrored copies (ZEGGS's `_mirror_x_`, train's `_mirrored`)
    and its held-out tail (`@tail`) are the same take."""
    return name.split("@", 1)[0].removesuffix("_mirrored").replace("_mirror_x_", "_x_")


def sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_info(path) -> dict:
    """The info a model or checkpoint file carries (`motus.info` of a .safetensors, `info` of a .pt)."""
    if str(path).endswith(".safetensors"):
        from safetensors import safe_open
        with safe_open(str(path), "np") as f:
            return json.loads((f.metadata() or {}).get("motus.info", "{}"))
    import torch
    return torch.load(str(path), map_location="cpu", weights_only=False).get("info", {})


def corpus_takes(data) -> set[str]:
    """The takes of data.train spoken by a speaker who has speech somewhere in the corpus."""
    speakers = {c.identity for c in list(data.train) + list(data.val) if c.audio is not None}
    return {take_name(c.name) for c in data.train if c.identity in speakers}


def record(data, ancestors: list[tuple[str, str, dict | None]]) -> dict:
    """The provenance a new checkpoint carries: this corpus's training takes united with each
    ancestor's record. ancestors: (role, path, its info or None when unknown)."""
    takes, unrecorded = corpus_takes(data), []
    for role, path, info in ancestors:
        prov = (info or {}).get("provenance")
        if prov is not None:
            takes |= set(prov.get("takes", []))
            unrecorded += [u for u in prov.get("unrecorded", []) if u not in unrecorded]
        else:
            entry = {"role": role, "file": Path(str(path)).name, "sha256": sha256(path)}
            if entry["sha256"] not in {u["sha256"] for u in unrecorded}:
                unrecorded.append(entry)
    return {"takes": sorted(takes), "unrecorded": unrecorded}


def registry(path=REGISTRY) -> dict:
    return json.loads(Path(path).read_text())["files"]


def seen_takes(model_path, reg: dict | None = None) -> tuple[set[str] | None, str]:
    """(takes the model file trained on, how that is known), or (None, why it cannot be known)."""
    reg = registry() if reg is None else reg
    info = file_info(model_path)
    prov = info.get("provenance")
    if prov is None:
        digest = sha256(model_path)
        if digest in reg:
            return set(reg[digest]["takes"]), f"registry entry '{reg[digest]['name']}'"
        return None, "no provenance in its motus.info and its SHA-256 is not in " + REGISTRY.name
    takes = set(prov.get("takes", []))
    for u in prov.get("unrecorded", []):
        if u["sha256"] not in reg:
            return None, f"its {u['role']} {u['file']} (sha256 {u['sha256'][:12]}) recorded nothing and is not in {REGISTRY.name}"
        takes |= set(reg[u["sha256"]]["takes"])
    return takes, "motus.info provenance" + (" and the registry" if prov.get("unrecorded") else "")
