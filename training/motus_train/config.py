"""Model + diffusion hyperparameters: one dataclass, written whole into the exported weights.

The C++ runtime reads this object back from the safetensors metadata (`motus.config`), so every
field that changes the forward pass or the sampler lives here and nowhere else.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field

from .limits import (FALLBACK_GUIDANCE, FALLBACK_LIVE_STEPS, FALLBACK_OFFLINE_STEPS, FALLBACK_RETRIEVAL_STRENGTH,
                     MAX_GUIDANCE, MAX_RETRIEVAL_STRENGTH, MAX_STEPS, MIN_STEPS)

# Bumped whenever the tensor layout or forward semantics documented in training/EXPORT.md change.
EXPORT_FORMAT_VERSION = 1

PART_NAMES = ["root", "face", "head", "spine", "left_arm", "right_arm",
              "left_leg", "right_leg", "left_hand", "right_hand"]

# Emotion ids. BEAT's eight emotions have no data here; the Bandai styles that are emotions do
# (angry/happy/sad/tired/proud/not-confident/active), and everything else is "neutral".
DEFAULT_EMOTIONS = ["neutral", "happy", "angry", "sad", "tired", "proud", "not_confident", "active"]
DEFAULT_IDENTITIES = ["beat2_scott", "zeggs_actress", "bandai", "cmu_131"]


def _rep_defaults() -> tuple[int, list[int], str]:
    """Rep dim and per-column part ids from the motion representation (motus_train.representation)."""
    try:
        from . import representation as rep  
    except ImportError:  # not importable: placeholder width, even split into parts
        dim = 300
        return dim, [i * len(PART_NAMES) // dim for i in range(dim)], "placeholder"
    cols = [0] * rep.REP_DIM
    for p, name in enumerate(PART_NAMES):
        b, e = rep.PART_COLUMNS[name]
        cols[b:e] = [p] * (e - b)
    return int(rep.REP_DIM), cols, str(rep.REP_VERSION)


@dataclass
class MotusConfig:
    # --- data interfaces -------------------------------------------------------------------
    rep_dim: int = 0                     # motion representation width D (runtime/motion/representation.h kRepDim)
    column_part: list[int] = field(default_factory=list)  # part id of each rep column (len D)
    part_names: list[str] = field(default_factory=lambda: list(PART_NAMES))
    audio_dim: int = 109                 # runtime speech features per frame (features.h kFeatureDim)
    fps: int = 30
    features_version: str = "unknown"
    skeleton_version: str = "unknown"
    representation_version: str = "unknown"
    max_frames: int = 300                # longest window seen in training

    # --- motion branch / shared stage width ------------------------------------------------
    d_model: int = 128
    ffn: int = 384
    heads: int = 4
    motion_layers: int = 3
    # --- audio branch ----------------------------------------------------------------------
    audio_width: int = 64
    audio_ffn: int = 192
    audio_heads: int = 4
    audio_layers: int = 3
    # --- output stage: layers applied in sequence. The public MMoFusion code builds 2 output
    # layers but feeds both the same input and keeps only the last result (the first is dead
    # compute); here layer i+1 consumes layer i's output, as the paper's Eq. 8 describes.
    out_layers: int = 2

    # --- style matrix (identity ⊗ emotion) --------------------------------------------------
    emotions: list[str] = field(default_factory=lambda: list(DEFAULT_EMOTIONS))
    identities: list[str] = field(default_factory=lambda: list(DEFAULT_IDENTITIES))
    emotion_dim: int = 12
    identity_dim: int = 32
    style_dropout: float = 0.1           # p of zeroing the style matrix in training (CFG)

    # --- numerics ---------------------------------------------------------------------------
    dropout: float = 0.1
    ln_eps: float = 1e-5
    rope_base: float = 10000.0
    # Rotary frequencies of the motion branch repeat every this many features (0 = d_model, the
    # plain rotary). A model widened by copying its features (motus_train.widen) keeps the narrow
    # model's period, so every copy is rotated exactly as the original was.
    motion_rope_period: int = 0

    # --- diffusion --------------------------------------------------------------------------
    diffusion_steps: int = 1000
    schedule: str = "cosine"
    cosine_s: float = 0.008
    # "x0": the network's output is x0 (MMoFusion). "v": it outputs v = sqrt(ab)·eps - sqrt(1-ab)·x0
    # and x0 = sqrt(ab)·x_t - sqrt(1-ab)·v (Salimans & Ho 2022), so x_t passes straight through at
    # low noise; the x0 network could not reproduce its own near-clean input (EXPORT.md).
    prediction: str = "x0"
    guidance: float = FALLBACK_GUIDANCE  # default ω (MMoFusion evaluates with 3)
    uncond: str = "style"                # guidance's ∅ pass drops: "style" (MMoFusion) or "speech" (and style)
    # The runtime's default low-pass on this model's output, Hz (runtime/stream/pose_smoother.h); 0 = none.
    smooth_hz: float = 0.0
    # Live's own cutoff (< 0: smooth_hz): live windows are joined by their clamped context, not by
    # offline's cross-fades, and the CV chooses each apart (HISTORY Part 9).
    live_smooth_hz: float = -1.0
    # Sampler defaults the runtime reads as "the model's" (CLI, C API, Python): DDIM steps offline
    # and live, and the live guidance weight (< 0: the same as `guidance`).
    offline_steps: int = FALLBACK_OFFLINE_STEPS
    live_steps: int = FALLBACK_LIVE_STEPS
    live_guidance: float = -1.0
    # Retrieval-augmented sampling by default (docs/retrieval.md): off, inpaint, guide or init, and
    # its strength (runtime/model/model.cpp reads both; a flag or argument overrides them).
    retrieval: str = "off"
    retrieval_strength: float = FALLBACK_RETRIEVAL_STRENGTH
    # Detail path taps (0 = none): x0 = y + g(t) ⊙ (dwconv(x_t) − y), a per-column temporal filter of
    # the noisy input mixed in by gains from the time embedding, so detail need not pass the trunk.
    detail_taps: int = 0

    @property
    def n_parts(self) -> int:
        return len(self.part_names)

    @property
    def style_dim(self) -> int:
        return self.emotion_dim * self.identity_dim

    def validate(self) -> "MotusConfig":
        if self.rep_dim <= 0 or len(self.column_part) != self.rep_dim:
            raise ValueError(f"rep_dim {self.rep_dim} needs column_part of that length, got {len(self.column_part)}")
        if any(not 0 <= p < self.n_parts for p in self.column_part):
            raise ValueError("column_part holds a part id outside part_names")
        if self.d_model % self.heads or self.audio_width % self.audio_heads:
            raise ValueError("widths must divide by head counts")
        if self.d_model % 2 or self.audio_width % 2:
            raise ValueError("rotary positions need even widths")
        if self.motion_rope_period and (self.motion_rope_period % 2 or self.d_model % self.motion_rope_period):
            raise ValueError(f"motion_rope_period must be 0 or an even divisor of d_model, got {self.motion_rope_period}")
        if self.uncond not in ("style", "speech"):
            raise ValueError(f"uncond must be 'style' or 'speech', got {self.uncond!r}")
        if not (MIN_STEPS <= self.offline_steps <= MAX_STEPS and MIN_STEPS <= self.live_steps <= MAX_STEPS):
            raise ValueError(f"offline_steps / live_steps must be in {MIN_STEPS}..{MAX_STEPS}, "
                             f"got {self.offline_steps} / {self.live_steps}")
        if not self.live_guidance <= MAX_GUIDANCE:
            raise ValueError(f"live_guidance must be <= {MAX_GUIDANCE:g}, got {self.live_guidance}")
        if self.retrieval not in ("off", "inpaint", "guide", "init"):
            raise ValueError(f"retrieval must be off, inpaint, guide or init, got {self.retrieval!r}")
        if not 0.0 < self.retrieval_strength <= MAX_RETRIEVAL_STRENGTH:
            raise ValueError(f"retrieval_strength must be in (0, {MAX_RETRIEVAL_STRENGTH:g}], got {self.retrieval_strength}")
        if not 0.0 <= self.smooth_hz < self.fps / 2:
            raise ValueError(f"smooth_hz must be in [0, {self.fps / 2}), got {self.smooth_hz}")
        if not self.live_smooth_hz < self.fps / 2:
            raise ValueError(f"live_smooth_hz must be below {self.fps / 2} (< 0: smooth_hz), got {self.live_smooth_hz}")
        if self.detail_taps and (self.detail_taps < 3 or self.detail_taps > 31 or self.detail_taps % 2 == 0):
            raise ValueError(f"detail_taps must be 0 or odd in 3..31, got {self.detail_taps}")
        if self.detail_taps and self.prediction != "x0":
            raise ValueError("detail_taps needs prediction x0")
        if self.schedule != "cosine" or self.prediction not in ("x0", "v"):
            raise ValueError("only the cosine schedule with x0 or v prediction is implemented")
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, d: dict) -> "MotusConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown config keys {sorted(unknown)}")
        return cls(**d).validate()


def with_rep_defaults(cfg: MotusConfig) -> MotusConfig:
    if cfg.rep_dim == 0:
        cfg.rep_dim, cfg.column_part, cfg.representation_version = _rep_defaults()
    return cfg


def default_config(**overrides) -> MotusConfig:
    """The shipped size: chosen for live windows on 2 CPU cores (see assets/models/MODEL_CARD.md)."""
    return with_rep_defaults(MotusConfig(**overrides)).validate()


def paper_config(**overrides) -> MotusConfig:
    """MMoFusion as its paper/public code configure it (REFERENCE.md): 384/1024/8, audio 96, 4/4/2."""
    base = dict(d_model=384, ffn=1024, heads=8, motion_layers=4, audio_width=96, audio_ffn=1024,
                audio_heads=8, audio_layers=4, out_layers=2, emotion_dim=12, identity_dim=32,
                emotions=["neutral", "happiness", "anger", "sadness", "contempt", "surprise", "fear", "disgust"],
                identities=[f"beat_{i}" for i in range(1, 31)])
    base.update(overrides)
    return with_rep_defaults(MotusConfig(**base)).validate()


def tiny_config(**overrides) -> MotusConfig:
    """For tests: a few thousand parameters, seconds to train."""
    base = dict(d_model=32, ffn=64, heads=4, motion_layers=1, audio_width=16, audio_ffn=32,
                audio_heads=2, audio_layers=1, out_layers=2, emotion_dim=4, identity_dim=4, dropout=0.0)
    base.update(overrides)
    return with_rep_defaults(MotusConfig(**base)).validate()
