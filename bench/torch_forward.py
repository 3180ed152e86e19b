"""Times the PyTorch twin on inputs written by `motus bench model --compare-torch`.

argv: model.safetensors inputs_dir threads repeats. Reads raw float32 files written by the C++
side (x_t, t, audio, emotion, identity, keep as float32), writes out.f32 (x0 of the last run),
prints one JSON line {"ms_per_forward": best of the repeats, "ms_median": ...}. The best run is
the one least disturbed by neighbours on a shared host, as the engine's side takes its best too.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "training"))
from motus_train.export import load  # noqa: E402


def main() -> int:
    path, d, threads, repeats = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    torch.set_num_threads(threads)
    model, _, _ = load(path)
    shape = json.loads((d / "shape.json").read_text())
    B, T, D, A = shape["batch"], shape["frames"], shape["rep_dim"], shape["audio_dim"]
    rd = lambda n, *s: torch.from_numpy(np.fromfile(d / n, np.float32).reshape(*s))
    x, t, a = rd("x_t.f32", B, T, D), rd("t.f32", B).long(), rd("audio.f32", B, T, A)
    emo, ide, keep = rd("emotion.f32", B).long(), rd("identity.f32", B).long(), rd("keep.f32", B)
    with torch.inference_mode():
        out = model(x, t, a, emo, ide, keep, raw=True)  # warm-up; raw: the network, as the C++ graph
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = model(x, t, a, emo, ide, keep, raw=True)
            times.append(time.perf_counter() - t0)
    out.numpy().astype(np.float32).tofile(d / "out.f32")
    print(json.dumps({"ms_per_forward": 1e3 * float(np.min(times)), "ms_median": 1e3 * float(np.median(times)),
                      "threads": torch.get_num_threads()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
