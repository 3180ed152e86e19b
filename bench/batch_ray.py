"""The Ray side of `motus bench batch`: renders the clips of a folder on a local Ray cluster
(ray.init with N CPUs) through motus.ray.render_dataset and prints one JSON line with the cluster
start-up time and the render time. Run by the C++ bench; not a test."""
import json
import os
import sys
import time
from pathlib import Path

root = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(root / "apps/python"))


def main() -> None:
    clips, out, workers = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
    import ray
    import motus.ray as mray
    t0 = time.perf_counter()
    env = {"PYTHONPATH": str(root / "apps/python"), "MOTUS_BUILD": os.environ.get("MOTUS_BUILD", str(root / "build"))}
    ray.init(num_cpus=workers, include_dashboard=False, namespace="motus", runtime_env={"env_vars": env},
             log_to_driver=False, _node_ip_address="127.0.0.1")
    started = time.perf_counter() - t0
    items = [{"audio": str(p), "id": p.stem} for p in sorted(clips.glob("*.wav"))]
    t1 = time.perf_counter()
    res = mray.render_dataset(items, out, num_workers=workers, progress=False)
    seconds = time.perf_counter() - t1
    ray.shutdown()
    print(json.dumps({"startup_s": started, "seconds": seconds, "rendered": sum(r["status"] == "rendered" for r in res)}))


if __name__ == "__main__":
    main()
