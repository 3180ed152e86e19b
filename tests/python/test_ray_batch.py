"""motus.ray.render_dataset on a real local Ray cluster (2 CPUs, loopback): 12 short clips, one
worker killed with ray.kill mid-run. Every item ends with its outputs or a failure line, the
retried item's files are byte-identical to a clean run's (seeded), and no output is committed
twice (the batch journal)."""
import json
import os
import threading
import time

import pytest

from motus_pkg import ROOT, cut_clips, motus

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def cluster():
    env = {"PYTHONPATH": str(ROOT / "apps/python"), "MOTUS_BUILD": os.environ["MOTUS_BUILD"]}
    ray.init(num_cpus=2, include_dashboard=False, namespace="motus", runtime_env={"env_vars": env},
             log_to_driver=False, _node_ip_address="127.0.0.1")
    yield
    ray.shutdown()


def test_render_dataset_survives_a_killed_worker(cluster, tmp_path):
    import motus.ray as mray
    clips = cut_clips(tmp_path, 12, seconds=3.0)
    items = [{"audio": str(c), "id": f"c{i:02d}", "seed": i} for i, c in enumerate(clips)]
    items.append({"audio": str(tmp_path / "nope.wav"), "id": "bad"})
    out = tmp_path / "ray"
    killed = []

    def killer():
        journal = out / ".motus-batch" / "journal.jsonl"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (journal.exists() and journal.read_text().count("\n") >= 1):
            time.sleep(0.01)
        a = ray.get_actor("motus-worker-0", namespace="motus")
        killed.append(ray.get(a.pid.remote()))
        ray.kill(a, no_restart=True)

    t = threading.Thread(target=killer)
    t.start()
    res = mray.render_dataset(items, out, num_workers=2, outputs=("bvh", "npz"), progress=False)
    t.join()
    assert killed, "no worker was killed"
    by_id = {r["id"]: r for r in res}
    assert by_id["bad"]["status"] == "failed" and "nope.wav" in by_id["bad"]["error"]
    for it in items[:-1]:
        assert by_id[it["id"]]["status"] == "rendered", by_id[it["id"]]
        assert (out / f"{it['id']}.bvh").exists() and (out / f"{it['id']}.npz").exists()
    retried = [r for r in res if r["attempts"] > 1]
    assert retried, "the killed worker's item was not retried"
    fails = [json.loads(l) for l in (out / "failures.jsonl").read_text().splitlines()]
    assert [f["id"] for f in fails] == ["bad"]
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]

    journal = [json.loads(l) for l in (out / ".motus-batch/journal.jsonl").read_text().splitlines()]
    written = [w for j in journal for w in j["written"]]
    assert len(written) == len(set(written)) == 24  # committed once each, whatever died
    assert {j["worker"].split(":")[1] for j in journal} - {str(k) for k in killed}  # the others worked

    # A clean run of the same items on one machine: the same bytes, retried or not.
    clean = tmp_path / "clean"
    motus.render_many(items[:-1], clean, workers=2, outputs=("bvh", "npz"), progress=False)
    for it in items[:-1]:
        for ext in ("bvh", "npz"):
            assert (out / f"{it['id']}.{ext}").read_bytes() == (clean / f"{it['id']}.{ext}").read_bytes()

    # A re-run on the cluster renders nothing.
    again = mray.render_dataset(items[:-1], out, num_workers=2, progress=False)
    assert {r["status"] for r in again} == {"skipped"}


def test_render_dataset_to_an_fsspec_uri(cluster, tmp_path):
    """An object-store style URI: workers render locally and upload each finished file."""
    pytest.importorskip("fsspec")
    import motus.ray as mray
    clips = cut_clips(tmp_path, 2, seconds=2.0)
    items = [{"audio": str(c), "id": f"u{i}", "seed": i} for i, c in enumerate(clips)]
    store = tmp_path / "store"
    store.mkdir()
    res = mray.render_dataset(items, f"local://{store}", num_workers=2, outputs=("bvh",), progress=False)
    assert [r["status"] for r in res] == ["rendered", "rendered"]
    assert sorted(p.name for p in store.iterdir()) == ["u0.bvh", "u1.bvh"]
    clean = tmp_path / "clean"
    motus.render_many(items, clean, workers=1, progress=False)
    assert (store / "u0.bvh").read_bytes() == (clean / "u0.bvh").read_bytes()
    again = mray.render_dataset(items, f"local://{store}", num_workers=2, progress=False)
    assert [r["status"] for r in again] == ["skipped", "skipped"]
