"""Training windows from clips: random lengths, LMM masks (parts, time), frame-rate downsampling,
inpainting context, style labels. Pure numpy so a batch costs nothing next to the model."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .audio_gain import apply_gain

N_PARTS = 10
# Root columns that are rates (yaw rate, XZ velocity): runtime/motion/representation.h layout.
VELOCITY_COLUMNS = (0, 1, 2)


@dataclass
class Clip:
    name: str                      # file it came from (validation is held out by file)
    source: str                    # beat2 | zeggs | bandai | cmu ...
    rep: np.ndarray                # (T, D) float32, un-normalised representation at 30 fps
    parts: np.ndarray              # (P,) bool: parts this capture has
    identity: int
    emotion: int
    audio: Optional[np.ndarray] = None  # (T, A) float32 features, or None for motion-only
    meta: dict = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return int(self.rep.shape[0])


@dataclass
class MaskSettings:
    part_mask_p: float = 0.5       # chance a window hides some available parts of x_t
    part_hide_p: float = 0.3       # per part, when hiding
    time_mask_p: float = 0.3       # chance a window hides a time span of x_t
    known_p: float = 0.4           # chance a window carries inpainting context
    downsample_p: float = 0.25     # chance of 2x / 3x frame-rate downsampling (motion-only)


def compute_stats(clips: list[Clip], rep_dim: int, column_part: np.ndarray, audio_dim: int,
                  balance: bool = True, floor: float = 0.05) -> dict:
    """Per-column mean/std over frames of clips that have that column's part.

    balance: every source counts equally (the mixture of per-source Gaussians), not every frame.
    Frame-weighted statistics let the hours of motion-only capture set the scale: Bandai's
    near-pure-hinge forearms gave one 6D column a std of 0.03 that BEAT2's forearms span ±0.5, so
    the speech captures sat at ±24σ, where the Huber loss is flat, and the model could not even
    reproduce a clean BEAT2 input. std is floored (rad/m units, ~3°) so near-constant columns are
    not blown up."""
    groups: dict[str, list[Clip]] = {}
    for c in clips:
        groups.setdefault(c.source if balance else "all", []).append(c)
    means, variances, present = [], [], []
    for group in groups.values():
        n, s1, s2 = np.zeros(rep_dim), np.zeros(rep_dim), np.zeros(rep_dim)
        for c in group:
            have = c.parts[column_part].astype(np.float64)
            x = c.rep.astype(np.float64)
            n += have * c.frames
            s1 += have * x.sum(0)
            s2 += have * (x ** 2).sum(0)
        m = s1 / np.maximum(n, 1)
        means.append(m)
        variances.append(np.maximum(s2 / np.maximum(n, 1) - m ** 2, 0))
        present.append(n > 0)
    w = np.asarray(present, np.float64)                     # (sources, D)
    cnt = w.sum(0)
    mean = (w * np.asarray(means)).sum(0) / np.maximum(cnt, 1)
    var = (w * (np.asarray(variances) + (np.asarray(means) - mean) ** 2)).sum(0) / np.maximum(cnt, 1)
    std = np.where(cnt > 0, np.maximum(np.sqrt(var), floor), 1.0)
    mean = np.where(cnt > 0, mean, 0.0)
    aud = [c.audio for c in clips if c.audio is not None]
    if aud:
        a = np.concatenate(aud).astype(np.float64)
        am, asd = a.mean(0), np.maximum(a.std(0), 1e-3)
    else:
        am, asd = np.zeros(audio_dim), np.ones(audio_dim)
    f = lambda v: np.asarray(v, np.float32)
    return {"motion_mean": f(mean), "motion_std": f(std), "audio_mean": f(am), "audio_std": f(asd)}


def downsample(rep: np.ndarray, start: int, length: int, k: int) -> np.ndarray:
    """Frames start, start+k, ...; rate columns become the sum of the k rates they span (the
    displacement over k source frames, per new frame), as LMM recomputes velocities."""
    idx = start + k * np.arange(length)
    out = rep[idx].copy()
    if k > 1:
        v = rep[:, VELOCITY_COLUMNS]
        c = np.cumsum(v, 0)
        summed = c[idx] - c[np.maximum(idx - k, 0)]
        out[:, VELOCITY_COLUMNS] = np.where((idx - k < 0)[:, None], v[idx] * k, summed)
    return out


def stretch(x: np.ndarray, start: int, n_src: int, n_out: int, rate_columns=()) -> np.ndarray:
    """Frames [start, start + n_src) resampled to n_out frames by linear interpolation: the span
    played n_src / n_out times faster. Rate columns (per-frame displacements) scale by that factor,
    so the distance travelled over the span is kept."""
    if n_src == n_out:
        return x[start:start + n_out].copy()
    pos = start + np.arange(n_out) * (n_src / n_out)   # the same factor the rates get
    i0 = np.minimum(np.floor(pos).astype(np.int64), start + n_src - 1)
    i1 = np.minimum(i0 + 1, start + n_src - 1)
    w = (pos - i0)[:, None].astype(np.float32)
    out = (x[i0] * (1 - w) + x[i1] * w).astype(x.dtype)
    if len(rate_columns):
        out[:, list(rate_columns)] *= n_src / n_out
    return out


class WindowSampler:
    def __init__(self, clips: list[Clip], stats: dict, column_part, n_parts: int = N_PARTS,
                 min_frames: int = 30, max_frames: int = 300, tokens_per_batch: int = 2400,
                 masks: MaskSettings | None = None, speech: bool = False, style_dropout: float = 0.1,
                 seed: int = 0, speech_dropout: float = 0.0, gain_db: float = 0.0, tempo: float = 0.0):
        """speech_dropout: share of paired windows whose speech AND style are both dropped, the
        unconditional pass of guidance with uncond "speech" (LMM's prior batches drop the speech
        but keep the style). gain_db: each paired window's speech is played at a gain drawn
        uniformly from +-gain_db (audio_gain.py), so the input level stops being a cue. tempo: each
        paired window is a span (1 +- tempo) times its length played in its length, the speech
        features and the motion stretched together (`stretch`), so the model sees the same speaker
        talk faster and slower with gestures that keep up (interpolating the feature frames stands
        in for a pitch-preserving time stretch of the audio)."""
        self.clips = [c for c in clips if c.frames >= min_frames]
        if not self.clips:
            raise ValueError(f"no clip has {min_frames} frames")
        self.stats = stats
        self.col_part = np.asarray(column_part)
        self.n_parts = n_parts
        self.min_frames, self.max_frames = min_frames, max_frames
        self.tokens = tokens_per_batch
        self.masks = masks or MaskSettings()
        self.speech = speech
        self.style_dropout = style_dropout
        self.speech_dropout = speech_dropout
        self.gain_db = gain_db
        self.tempo = tempo
        self.rng = np.random.default_rng(seed)
        self.lengths = np.array([c.frames for c in self.clips])

    def _pick(self, need: int) -> Clip:
        ok = np.flatnonzero(self.lengths >= need)
        if len(ok) == 0:
            ok = np.array([int(np.argmax(self.lengths))])
        w = self.lengths[ok].astype(np.float64)
        return self.clips[int(self.rng.choice(ok, p=w / w.sum()))]

    def batch(self, frames: int | None = None, batch_size: int | None = None) -> dict:
        r, m = self.rng, self.masks
        longest = int(self.lengths.max())
        t = int(frames or r.integers(self.min_frames, min(self.max_frames, longest) + 1))
        b = int(batch_size or max(2, self.tokens // t))
        d = len(self.col_part)
        out = {k: [] for k in ("x0", "audio", "emotion", "identity", "keep", "known_mask", "visible",
                               "weight", "audio_present")}
        for _ in range(b):
            k = 1
            if not self.speech and r.random() < m.downsample_p:
                k = int(r.choice([2, 3]))
            clip = self._pick(t * k)
            if clip.frames < t * k:
                k = 1
            t_eff = min(t, clip.frames)
            n_src = t_eff
            if self.speech and self.tempo > 0 and clip.audio is not None and k == 1:
                n_src = int(round(t_eff * r.uniform(1.0 - self.tempo, 1.0 + self.tempo)))
                n_src = min(max(n_src, 2), clip.frames)
            start = int(r.integers(0, clip.frames - max(t_eff * k, n_src) + 1))
            if n_src != t_eff:
                rep = stretch(clip.rep, start, n_src, t_eff, VELOCITY_COLUMNS)
            else:
                rep = downsample(clip.rep, start, t_eff, k)
            if t_eff < t:  # only when no clip is long enough: repeat the last frame (weight 0)
                rep = np.concatenate([rep, np.repeat(rep[-1:], t - t_eff, 0)])
            x0 = (rep - self.stats["motion_mean"]) / self.stats["motion_std"]
            avail = np.repeat(clip.parts[None, :].astype(np.float32), t, 0)
            avail[t_eff:] = 0
            weight = avail[:, self.col_part]

            # Every part is visible unless a random LMM mask hides it: inference runs with V = 1
            # (EXPORT.md), so parts a capture lacks (always face, often hands) must not put their
            # empty tokens into every training window; their columns only drop out of the loss.
            vis = np.ones_like(avail)
            vis[t_eff:] = 0
            if not self.speech or r.random() < 0.5:   # LMM random masks; lighter while fine-tuning
                if r.random() < m.part_mask_p:
                    hide = (r.random(self.n_parts) < m.part_hide_p) & clip.parts
                    if hide.sum() < clip.parts.sum():  # keep at least one part visible
                        vis[:, hide] = 0
                if r.random() < m.time_mask_p:
                    span = int(r.integers(max(1, t // 10), max(2, t // 2)))
                    s0 = int(r.integers(0, t - span + 1))
                    vis[s0:s0 + span] = 0
            known = np.zeros((t, self.n_parts), np.float32)
            if r.random() < m.known_p:
                if r.random() < 0.6:   # continuation: a prefix (the live overlap is 30 frames)
                    known[: int(r.integers(1, max(2, min(30, t // 2))))] = 1
                else:                  # in-betweening: head and tail keyframes
                    known[: int(r.integers(1, max(2, t // 6)))] = 1
                    known[t - int(r.integers(1, max(2, t // 6))):] = 1
                known *= avail
            has_audio = self.speech and clip.audio is not None and k == 1
            drop_both = has_audio and self.speech_dropout > 0 and r.random() < self.speech_dropout
            has_audio = has_audio and not drop_both
            if has_audio:
                a = stretch(clip.audio, start, n_src, t_eff)
                if len(a) < t:
                    a = np.concatenate([a, np.repeat(a[-1:], t - len(a), 0)])
                if self.gain_db > 0:
                    a = apply_gain(a, float(r.uniform(-self.gain_db, self.gain_db)))
                a = (a - self.stats["audio_mean"]) / self.stats["audio_std"]
            else:
                a = np.zeros((t, len(self.stats["audio_mean"])), np.float32)
            out["x0"].append(x0); out["audio"].append(a)
            out["emotion"].append(clip.emotion); out["identity"].append(clip.identity)
            out["keep"].append(0.0 if drop_both else float(r.random() >= self.style_dropout))
            out["known_mask"].append(known); out["visible"].append(vis); out["weight"].append(weight)
            out["audio_present"].append(float(has_audio))
        res = {}
        for key, v in out.items():
            dt = np.int64 if key in ("emotion", "identity") else np.float32
            res[key] = np.asarray(np.stack(v) if isinstance(v[0], np.ndarray) else v, dtype=dt)
        return res
