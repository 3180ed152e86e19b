"""Rendering many clips on one machine: one Model shared by worker threads (the GIL is released
while the model runs), the item rules of ``motus batch`` (apps/batch/): outputs written atomically,
finished items skipped, a bad item listed in ``failures.jsonl`` while the batch goes on."""
from __future__ import annotations

import json
import os
import socket
from concurrent.futures import ThreadPoolExecutor
from typing import Iterable, Mapping, Optional, Sequence, Union

from ._native_loader import native
from .model import Model, _library
from .motion import PathLike

Item = Union[str, "os.PathLike[str]", Mapping]


def read_manifest(path: PathLike) -> list[dict]:
    """The items of a CSV or JSONL manifest (see ``docs/batch.md``); relative paths are resolved
    from the manifest's folder. Items that are bad carry an ``error``."""
    return [dict(d) for d in native.read_manifest(os.fspath(path))]


def normalise_items(items: Union[PathLike, Iterable[Item]]) -> list[dict]:
    """A manifest path, or an iterable of audio paths and dicts, as item dicts with a line number
    (their position, from 1) and a unique id (duplicates become bad items)."""
    if isinstance(items, (str, os.PathLike)):
        return read_manifest(items)
    out, seen = [], {}
    for i, it in enumerate(items, 1):
        d = {"audio": os.fspath(it)} if isinstance(it, (str, os.PathLike)) else dict(it)
        d.setdefault("line", i)
        if "error" not in d:
            ident = d.get("id") or os.path.splitext(os.path.basename(str(d.get("audio", ""))))[0]
            if ident in seen:
                d["error"] = f"duplicate id '{ident}' (item {seen[ident]} has it)"
            else:
                seen[ident] = d["line"]
        out.append(d)
    return out


def item_json(item: Mapping) -> str:
    """The item's manifest keys as the JSON object the runtime's item parser reads."""
    d = {k: v for k, v in item.items() if k not in ("line", "error")}
    if d.get("audio") is not None:
        d["audio"] = os.fspath(d["audio"])
    return json.dumps(d)


def render_item(model: Model, item: Mapping, out_dir: PathLike, *, outputs: Sequence[str] = ("bvh",),
                avatar: Optional[PathLike] = None, size: Sequence[int] = (1280, 720), threads: int = 1,
                worker: Optional[str] = None) -> dict:
    """Renders (or skips, or fails) one item; never raises for a bad item. Returns its result:
    id, audio, line, status ("rendered", "skipped", "failed"), error, written, seconds."""
    w, h = (int(v) for v in size)
    return dict(native.run_item(model._m, item_json(item), os.getcwd(), int(item.get("line", 0)), os.fspath(out_dir),
                                list(outputs), os.fspath(avatar) if avatar else "", w, h,
                                worker or f"{socket.gethostname()}:{os.getpid()}", int(threads),
                                str(item.get("error", "")), _library(None, None)))


def write_failures(results: Sequence[Mapping], out_dir: PathLike) -> None:
    """Writes ``out_dir/failures.jsonl`` for these results (removed when none failed)."""
    native.write_failures([dict(r) for r in results], os.fspath(out_dir))


def render_many(items: Union[PathLike, Iterable[Item]], out_dir: PathLike, workers: Optional[int] = None, *,
                outputs: Sequence[str] = ("bvh",), model: Optional[Model] = None, avatar: Optional[PathLike] = None,
                size: Sequence[int] = (1280, 720), progress: bool = True) -> list[dict]:
    """Renders every item (a manifest path, or audio paths / item dicts with the manifest's keys)
    into ``out_dir`` with ``workers`` threads (None = one per core) sharing one model, and a tqdm
    progress bar. Returns the results in item order; ``failures.jsonl`` lists the failed ones."""
    todo = normalise_items(items)
    outputs = native.parse_outputs(outputs if isinstance(outputs, str) else ";".join(outputs))
    model = model or Model()
    os.makedirs(out_dir, exist_ok=True)
    workers = workers or os.cpu_count() or 1
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(todo), unit="clip", desc="motus")
    results: list[dict] = [{} for _ in todo]

    def run(i: int) -> None:
        results[i] = render_item(model, todo[i], out_dir, outputs=outputs, avatar=avatar, size=size)
        if bar is not None:
            bar.update(1)

    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(run, range(len(todo))))
    finally:
        if bar is not None:
            bar.close()
    write_failures(results, out_dir)
    return results
