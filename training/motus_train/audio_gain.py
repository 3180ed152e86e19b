"""What a constant input gain does to the runtime's speech features (runtime/stream/FEATURES.md),
applied to features already extracted, so training can play each paired window louder or quieter
without extracting again.

Why: the paired takes were recorded at very different levels (ZEGGS near -36 dBFS, BEAT2 near
-18 dBFS), so absolute loudness told the model which dataset it was hearing. The shipped model
before gain augmentation moved 2.9x as fast on the same BEAT2 speech played 12 dB quieter as on
it played 12 dB louder: a streamer's microphone gain set the avatar's energy. A gain of g dB
shifts every log-mel value by g (down to the -100 dB floor), MFCC 0 by 8 g (the orthonormal DCT
of a constant), the log energy by g ln(10)/10; pitch, voicing and onset strength do not depend
on the gain (YIN's normalised difference and the spectral flux are ratios of power), apart from
frames near the floors, which this leaves as they are."""
from __future__ import annotations

import numpy as np
from scipy.fft import dct

MEL = slice(0, 64)
MFCC = slice(64, 104)
ENERGY = 104
MEL_FLOOR_DB = -100.0      # 10 log10(1e-10): digital silence
ENERGY_EPS = 1e-10         # log energy = ln(mean(x^2) + 1e-10)


def apply_gain(feats: np.ndarray, gain_db: float) -> np.ndarray:
    """(T, 109) features of x -> the features of x * 10^(gain_db / 20), for a gain that does not
    clip. Frames of digital silence stay silent."""
    f = np.asarray(feats)
    if f.ndim != 2 or f.shape[1] < ENERGY + 1:
        raise ValueError(f"features of shape {f.shape}: expected (T, 109)")
    out = f.astype(np.float64, copy=True)
    mel = out[:, MEL]
    silent = mel <= MEL_FLOOR_DB
    mel = np.where(silent, MEL_FLOOR_DB, np.maximum(mel + gain_db, MEL_FLOOR_DB))
    out[:, MEL] = mel
    out[:, MFCC] = dct(mel, type=2, norm="ortho", axis=1)[:, :MFCC.stop - MFCC.start]
    power = np.maximum(np.exp(out[:, ENERGY]) - ENERGY_EPS, 0.0)
    out[:, ENERGY] = np.log(power * 10.0 ** (gain_db / 10.0) + ENERGY_EPS)
    return out.astype(f.dtype if np.issubdtype(f.dtype, np.floating) else np.float32)
