"""Rendering a batch on a Ray cluster: one actor per worker, each holding one Model, fed one item
at a time by the driver. The item rules are those of ``motus batch``: outputs are committed
atomically and never replaced, finished items are skipped, a bad item is a line in
``failures.jsonl``. A worker that dies (a node lost, ``ray.kill``) is replaced, and the item it
was rendering goes to the queue again (up to ``max_retries`` times); seeded items render the same
bytes wherever and however often they run.

``out_dir`` must be a path every node sees (a shared file system), or a URI that fsspec knows
(``s3://bucket/prefix``, ``gs://...``; fsspec and its back end installed on every node): workers
then render into a local folder and upload each finished file. See docs/batch.md.
"""
from __future__ import annotations

import collections
import glob
import os
import socket
import tempfile
from typing import Iterable, Mapping, Optional, Sequence, Union

from .batch import Item, normalise_items, write_failures
from .motion import PathLike

NAMESPACE = "motus"


def _is_uri(path: str) -> bool:
    return "://" in path and not path.startswith("file://")


class _Worker:
    """A Ray actor: one Model, one item at a time."""

    def __init__(self, model_path: Optional[str], out_dir: str, outputs: Sequence[str], avatar: Optional[str],
                 size: Sequence[int], threads: int) -> None:
        from .model import Model
        self.model = Model(model_path)
        self.out_dir, self.outputs, self.avatar, self.size, self.threads = out_dir, list(outputs), avatar, size, threads
        self.worker = f"{socket.gethostname()}:{os.getpid()}"
        self.local = tempfile.mkdtemp(prefix="motus-ray-") if _is_uri(out_dir) else None

    def render(self, item: Mapping) -> dict:
        from .batch import render_item
        if self.local is None:
            return render_item(self.model, item, self.out_dir, outputs=self.outputs, avatar=self.avatar,
                               size=self.size, threads=self.threads, worker=self.worker)
        return self._render_to_uri(item)

    def _render_to_uri(self, item: Mapping) -> dict:
        import fsspec
        from ._native_loader import native
        from .batch import item_json, render_item
        fs, root = fsspec.core.url_to_fs(self.out_dir)
        names = [] if "error" in item else native.item_outputs(item_json(item), self.outputs)
        remote = [f"{root.rstrip('/')}/{n}" for n in names]
        if remote and all(fs.exists(r) for r in remote):
            ident = os.path.splitext(names[0])[0]
            return {"id": ident, "audio": str(item.get("audio", "")), "line": int(item.get("line", 0)),
                    "status": "skipped", "error": "", "written": [], "seconds": 0.0, "audio_seconds": 0.0}
        r = render_item(self.model, item, self.local, outputs=self.outputs, avatar=self.avatar, size=self.size,
                        threads=self.threads, worker=self.worker)
        uploaded = []
        for path in r["written"]:
            target = f"{root.rstrip('/')}/{os.path.basename(path)}"
            fs.put_file(path, target)  # an object store's PUT is atomic: readers see all or nothing
            os.unlink(path)
            uploaded.append(target)
        r["written"] = uploaded
        return r

    def pid(self) -> int:
        return os.getpid()


def _remove_temporaries(out_dir: str) -> int:
    """Temporaries that killed workers left behind (DIR/.NAME.tmp-PID-N.EXT); only the driver calls
    this, once every worker is done."""
    n = 0
    for p in glob.glob(os.path.join(out_dir, ".*.tmp-*")):
        try:
            os.unlink(p)
            n += 1
        except OSError:
            pass
    return n


def render_dataset(items: Union[PathLike, Iterable[Item]], out_dir: PathLike, address: Optional[str] = None,
                   num_workers: Optional[int] = None, *, outputs: Sequence[str] = ("bvh",),
                   model_path: Optional[PathLike] = None, avatar: Optional[PathLike] = None,
                   size: Sequence[int] = (1280, 720), threads_per_worker: int = 1, max_retries: int = 3,
                   progress: bool = True, runtime_env: Optional[dict] = None) -> list[dict]:
    """Renders every item on a Ray cluster and returns the results in item order (each with an
    ``attempts`` count). ``address`` None joins the cluster of $RAY_ADDRESS or starts a local one;
    ``num_workers`` None is one worker per ``threads_per_worker`` CPUs of the cluster. Actors are
    named ``motus-worker-N`` in the ``motus`` namespace while the call runs."""
    import ray
    from ray.exceptions import RayActorError

    out = os.fspath(out_dir)
    if out.startswith("file://"):
        out = out[len("file://"):]
    if not _is_uri(out):
        out = os.path.abspath(out)
        os.makedirs(out, exist_ok=True)
    todo = normalise_items(items)
    for d in todo:  # workers on other nodes read the same paths: make them absolute here
        if "audio" in d and d["audio"] and not os.path.isabs(str(d["audio"])):
            d["audio"] = os.path.abspath(str(d["audio"]))
    if not ray.is_initialized():
        ray.init(address=address, namespace=NAMESPACE, runtime_env=runtime_env, log_to_driver=False)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    n = max(1, min(num_workers or max(1, cpus // max(1, threads_per_worker)), len(todo)))
    Actor = ray.remote(num_cpus=threads_per_worker, max_restarts=0)(_Worker)
    mp = os.fspath(model_path) if model_path else None
    av = os.path.abspath(os.fspath(avatar)) if avatar else None
    spawned = [0]

    def spawn(slot: int):
        name = f"motus-worker-{slot}" if spawned[0] < n else f"motus-worker-{slot}-r{spawned[0]}"
        spawned[0] += 1
        return Actor.options(name=name, namespace=NAMESPACE, lifetime=None).remote(
            mp, out, list(outputs), av, list(size), threads_per_worker)

    actors = [spawn(i) for i in range(n)]
    pending = collections.deque(range(len(todo)))
    attempts = [0] * len(todo)
    results: list[dict] = [{} for _ in todo]
    inflight: dict = {}
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(todo), unit="clip", desc="motus (ray)")

    def submit(slot: int) -> None:
        if pending:
            i = pending.popleft()
            attempts[i] += 1
            inflight[actors[slot].render.remote(todo[i])] = (slot, i)

    try:
        for s in range(n):
            submit(s)
        while inflight:
            ready, _ = ray.wait(list(inflight), num_returns=1)
            ref = ready[0]
            slot, i = inflight.pop(ref)
            try:
                results[i] = dict(ray.get(ref))
            except RayActorError as e:
                if attempts[i] > max_retries:
                    results[i] = {"id": str(todo[i].get("id", "")), "audio": str(todo[i].get("audio", "")),
                                  "line": int(todo[i].get("line", 0)), "status": "failed", "written": [],
                                  "error": f"its worker died {attempts[i]} times (last: {type(e).__name__})",
                                  "seconds": 0.0, "audio_seconds": 0.0}
                else:
                    pending.appendleft(i)
                actors[slot] = spawn(slot)
                submit(slot)
                continue
            except ray.exceptions.RayTaskError as e:  # a bug in the worker: the item fails, the batch goes on
                results[i] = {"id": str(todo[i].get("id", "")), "audio": str(todo[i].get("audio", "")),
                              "line": int(todo[i].get("line", 0)), "status": "failed", "written": [],
                              "error": str(e).strip().splitlines()[-1], "seconds": 0.0, "audio_seconds": 0.0}
            results[i]["attempts"] = attempts[i]
            if bar is not None:
                bar.update(1)
            submit(slot)
    finally:
        if bar is not None:
            bar.close()
        for a in actors:
            try:
                ray.kill(a)
            except Exception:
                pass
    for i, r in enumerate(results):
        r.setdefault("attempts", attempts[i])
    if not _is_uri(out):
        _remove_temporaries(out)
        write_failures(results, out)
    else:
        import json
        import fsspec
        fs, root = fsspec.core.url_to_fs(out)
        failed = [r for r in results if r.get("status") == "failed"]
        if failed:
            with fs.open(f"{root.rstrip('/')}/failures.jsonl", "w") as f:
                for r in failed:
                    f.write(json.dumps({k: r[k] for k in ("id", "audio", "line", "error")}) + "\n")
    return results
