"""The model, offline rendering, streams and motion completion."""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable, Literal, Optional, Union

import numpy as np

from . import _locate
from ._native_loader import native
from .motion import Motion, PathLike

Audio = Union[PathLike, np.ndarray]
Style = Union[str, int, None]


def _style(v: Style) -> str:
    return "0" if v is None else str(v)


def _audio(audio: Audio):
    return os.fspath(audio) if isinstance(audio, (str, os.PathLike)) else np.asarray(audio, dtype=np.float32)



def _library(library: Optional[str], retrieval: Optional[str]) -> str:
    """The library file for a call: given, else the default one ($MOTUS_LIBRARY, else the shipped
    library), which the model's default retrieval reads too; missing, it is an error only when
    retrieval is asked for (the model's default then runs without it, as the CLI does)."""
    if library:
        return str(library)
    try:
        return _locate.default_library_path()
    except FileNotFoundError:
        if retrieval and retrieval != "off":
            raise
        return ""

class Model:
    """A loaded motus model (the shipped one when ``path`` is None).

    Loading packs the weights for this CPU once; renders and streams on the same Model share them,
    and the GIL is released while the model runs, so threads can share one Model.
    """

    def __init__(self, path: Optional[PathLike] = None) -> None:
        self.path = os.fspath(path) if path is not None else _locate.default_model_path()
        self._m = native.Model(self.path)

    @property
    def emotions(self) -> list[str]:
        """The emotion table (names usable as ``emotion=``)."""
        return list(self._m.emotions)

    @property
    def identities(self) -> list[str]:
        """The speaker identity table (names usable as ``identity=``)."""
        return list(self._m.identities)

    @property
    def defaults(self) -> dict:
        """What None means: offline_steps, live_steps, offline_guidance, live_guidance, smooth_hz,
        live_smooth_hz, fps."""
        return dict(self._m.defaults)

    def render(self, audio: Audio, sample_rate: Optional[int] = None, *, steps: Optional[int] = None,
               guidance: Optional[float] = None, emotion: Style = None, identity: Style = None, seed: int = 0,
               smooth: Optional[float] = None, root: Literal["pinned", "free"] = "pinned",
               sampler: Literal["ddim", "ddpm"] = "ddim", uncond: Optional[str] = None, threads: int = 0,
               retrieval: Optional[str] = None, retrieval_strength: Optional[float] = None,
               library: Optional[str] = None) -> Motion:
        """Speech -> gestures, the motion ``motus render`` makes with the same settings.

        Args:
            audio: a speech file (WAV/FLAC/OGG, any rate) or a 1-D float array of mono samples.
            sample_rate: the array's rate in Hz (8000..192000); not used with a file.
            steps, guidance, smooth: None = the model's defaults (``defaults``); smooth 0 = off.
            emotion, identity: names or indices in the model's tables (None = 0).
            seed: the same speech and seed give the same motion.
            root: "pinned" keeps the avatar in place facing the camera; "free" is the model's path.
            threads: model threads (0 = every core).
            retrieval: "off", "inpaint", "guide" or "init" (None = the model's: off); retrieval_strength
                0..1 (None = the model's); library: the motion library (None = $MOTUS_LIBRARY, else the
                shipped one), read only when retrieval is on.

        Raises:
            FileNotFoundError: the audio file is missing. ValueError: bad audio or settings.
        """
        d = self._m.render(_audio(audio), sample_rate, steps, guidance, _style(emotion), _style(identity), int(seed),
                           smooth, root, sampler, uncond or "", int(threads), retrieval or "", retrieval_strength,
                           _library(library, retrieval))
        return Motion._from_native(d)

    def stream(self, mode: Literal["live", "offline"] = "live", *, threads: int = 0, steps: Optional[int] = None,
               guidance: Optional[float] = None, emotion: Style = None, identity: Style = None, seed: int = 0,
               space: Literal["canonical", "unity"] = "canonical", retrieval: Optional[str] = None,
               retrieval_strength: Optional[float] = None, library: Optional[str] = None) -> "Stream":
        """A speech stream with the C library's semantics (include/motus.h): live streams take audio
        without waiting and hand out poses at 30 Hz behind a playout delay; offline streams
        generate on ``feed`` and hold every pose after ``finish``."""
        return Stream(native.Stream(self._m, mode, int(threads), steps, guidance, _style(emotion), _style(identity),
                                    int(seed), space, retrieval or "", retrieval_strength, _library(library, retrieval)))

    def complete(self, motion: Motion, *, fill: Union[str, Iterable[str], None] = None, extend: float = 0.0,
                 parts: Union[str, Iterable[str], None] = None, missing_parts: bool = False,
                 audio: Optional[Audio] = None, sample_rate: Optional[int] = None, steps: Optional[int] = None,
                 guidance: Optional[float] = None, emotion: Style = None, identity: Style = None, seed: int = 0,
                 smooth: Optional[float] = None, threads: int = 0) -> Motion:
        """Regenerates part of a clip, as ``motus complete`` does: ``fill`` spans ("2.5-4",
        "75f-120f"), ``extend`` seconds past the end, only ``parts`` ("left_arm,right_hand"), or the
        parts the capture lacks (``missing_parts``), optionally under speech aligned to the clip."""
        fills = [fill] if isinstance(fill, str) else list(fill or [])
        part_text = parts if isinstance(parts, str) or parts is None else ",".join(parts)
        d = self._m.complete(motion.rotations, motion.root_position, float(motion.fps), fills, float(extend),
                             part_text or "", bool(missing_parts), None if audio is None else _audio(audio),
                             sample_rate, steps, guidance, _style(emotion), _style(identity), int(seed), smooth,
                             int(threads))
        return Motion._from_native(d)

    def __repr__(self) -> str:
        return f"motus.Model({self.path!r})"


@dataclass
class Pose:
    """One pose of a stream: ``time`` in seconds of stream time, ``root_position`` (3,),
    ``rotations`` (J, 4) quaternions x, y, z, w, ``expressions`` (K,) in motus.face_names() order."""

    time: float
    root_position: np.ndarray
    rotations: np.ndarray
    expressions: np.ndarray


class Stream:
    """A speech stream (``Model.stream``). Use it as a context manager or call ``close``."""

    def __init__(self, s) -> None:
        self._s = s

    def feed(self, samples: np.ndarray, rate: int) -> bool:
        """Queues mono samples at ``rate`` Hz. Returns False when a live stream's input queue was
        full and some were dropped (fed faster than real time); the stream goes on."""
        return bool(self._s.feed(np.ascontiguousarray(samples, dtype=np.float32), int(rate)))

    def poll(self, now: Optional[float] = None) -> Optional[Pose]:
        """The next pose due at or before ``now`` seconds of stream time, or None. ``now=None``
        takes the next pose as soon as it exists."""
        r = self._s.poll(-1.0 if now is None else float(now))
        return None if r is None else Pose(*r)

    def finish(self) -> None:
        """Declares the end of the speech: the rest of the audio becomes poses."""
        self._s.finish()

    def stats(self) -> dict:
        """Latency (p95/median ms), deadline misses, poses out, drops, steps and guidance in use."""
        return dict(self._s.stats())

    def set_style(self, emotion: int, identity: int) -> None:
        self._s.set_style(int(emotion), int(identity))

    def set_guidance(self, guidance: float) -> None:
        self._s.set_guidance(float(guidance))

    def set_smoothing(self, cutoff_hz: float) -> None:
        self._s.set_smoothing(float(cutoff_hz))

    def close(self) -> None:
        self._s.close()

    def __enter__(self) -> "Stream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def complete(motion: Motion, *, model: Optional[Model] = None, **kwargs) -> Motion:
    """``Model.complete`` on ``model`` (the shipped model when None)."""
    return (model or Model()).complete(motion, **kwargs)
