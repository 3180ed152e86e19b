import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
torch.set_num_threads(1)  # see train.py --threads: 2 threads spin on a shared machine


def write_corpus(folder: Path, frames: int) -> Path:
    """A synthetic corpus cache (corpus.pkl) in `folder`, as `--data` takes it."""
    import pickle
    from motus_train import corpus
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "corpus.pkl", "wb") as f:
        pickle.dump(corpus.synthetic(frames=frames), f)
    return folder


@pytest.fixture
def synthetic_data(tmp_path):
    """A synthetic corpus cache of 300-frame takes (tails of 60 frames at --val-tail 0.2)."""
    return write_corpus(tmp_path / "data", 300)
