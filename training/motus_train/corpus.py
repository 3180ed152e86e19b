"""The training corpus: clips from the motion data build (training/DATA.md), labelled with
identity and emotion ids, split into train/validation by file."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .config import DEFAULT_EMOTIONS, DEFAULT_IDENTITIES
from .windows import Clip

# Bandai style -> emotion. Styles that are emotions map to their emotion; character styles
# (childish, feminine, giant, old, ...) are not emotions and count as neutral.
STYLE_EMOTION = {"normal": "neutral", "neutral": "neutral", "happy": "happy", "angry": "angry", "sad": "sad",
                 "tired": "tired", "exhausted": "tired", "proud": "proud", "not-confident": "not_confident",
                 "not_confident": "not_confident", "active": "active"}


@dataclass
class Corpus:
    train: list[Clip]
    val: list[Clip]
    emotions: list[str] = field(default_factory=lambda: list(DEFAULT_EMOTIONS))
    identities: list[str] = field(default_factory=lambda: list(DEFAULT_IDENTITIES))
    features_version: str = "unknown"
    skeleton_version: str = "unknown"

    def summary(self) -> dict:
        out: dict = {}
        for split, clips in (("train", self.train), ("val", self.val)):
            for c in clips:
                key = f"{split}/{c.source}" + ("+speech" if c.audio is not None else "")
                e = out.setdefault(key, {"files": 0, "minutes": 0.0})
                e["files"] += 1
                e["minutes"] = round(e["minutes"] + c.frames / 1800.0, 2)
        return out


def split_tails(c: Corpus, frac: float) -> Corpus:
    """Every paired take, in train or validation, split in time: its first (1 - frac) trains and
    its last `frac` is held out, as clip `<take>@tail` (meta: take, tail_start = its first frame).
    So every speaker and style is in training and each has held-out speech. Motion-only clips keep
    their split."""
    import dataclasses
    if not 0.0 < frac < 1.0:
        raise ValueError(f"tail fraction {frac}: expected 0 < frac < 1")
    train, val = [], []
    for split, clips in (("train", c.train), ("val", c.val)):
        for clip in clips:
            if clip.audio is None:
                (train if split == "train" else val).append(clip)
                continue
            cut = int(round(clip.frames * (1.0 - frac)))
            if cut < 30 or clip.frames - cut < 30:   # too short to split into two usable windows
                (train if split == "train" else val).append(clip)
                continue
            train.append(dataclasses.replace(clip, rep=clip.rep[:cut], audio=clip.audio[:cut],
                                             meta={**clip.meta, "take": clip.name, "head_frames": cut}))
            val.append(dataclasses.replace(clip, name=clip.name + "@tail", rep=clip.rep[cut:], audio=clip.audio[cut:],
                                           meta={**clip.meta, "take": clip.name, "tail_start": cut}))
    return dataclasses.replace(c, train=train, val=val)


def synthetic(n_clips: int = 6, frames: int = 200, rep_dim: int = 316, audio_dim: int = 109,
              seed: int = 0, with_audio: bool = True) -> Corpus:
    """Smooth random clips whose motion follows their 'speech' (tests and smoke runs only)."""
    rng = np.random.default_rng(seed)
    clips = []
    for i in range(n_clips):
        tt = np.arange(frames)[:, None] / 30.0
        f = rng.uniform(0.5, 2.0, (1, 8))
        audio = np.sin(2 * np.pi * f * tt + rng.uniform(0, 6, (1, 8)))
        feats = np.concatenate([audio, rng.normal(0, 0.1, (frames, audio_dim - 8))], 1).astype(np.float32)
        mix = rng.normal(0, 0.3, (8, rep_dim))
        rep = (audio @ mix).astype(np.float32)
        parts = np.ones(10, bool)
        if i % 3 == 2:
            parts[6:8] = False   # a capture without legs
        clips.append(Clip(f"synthetic_{i}", "synthetic", rep, parts, identity=i % 2, emotion=i % 3,
                          audio=feats if with_audio else None))
    return Corpus(clips[:-1], clips[-1:])


def load(path: str) -> Corpus:
    """A corpus cache written by motus_train.corpus_build (`<path>/corpus.pkl`)."""
    import pickle
    from pathlib import Path
    f = Path(path) / "corpus.pkl" if Path(path).is_dir() else Path(path)
    if not f.exists():
        raise FileNotFoundError(f"{f}: no corpus cache; build it: python -m motus_train.corpus_build --out {path}")
    with open(f, "rb") as fh:
        return pickle.load(fh)
