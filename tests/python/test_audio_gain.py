"""motus_train.audio_gain (the gain augmentation of training) against the C++ feature extractor
run on the same real speech played louder and quieter: the shifted features must be the features
of the scaled audio, or the model would be trained on inputs the runtime never produces."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "training"))
from motus_train.audio_gain import apply_gain  # noqa: E402
from motus_train.native import load_native  # noqa: E402

BUILD = Path(os.environ.get("MOTUS_BUILD", Path(__file__).resolve().parents[2] / "build"))
SAMPLE = REPO / "assets" / "samples" / "beat2_scott_excerpt.wav"


@pytest.fixture(scope="module")
def mf():
    os.environ.setdefault("MOTUS_BUILD", str(BUILD))
    return load_native("features")


@pytest.fixture(scope="module")
def speech(mf):
    x = np.asarray(mf.load_audio(str(SAMPLE)))
    assert len(x) > 10 * 16000
    return x


@pytest.mark.parametrize("gain_db", [-12.0, -6.0, 3.5, 6.0])
def test_shifted_features_are_the_features_of_the_scaled_speech(mf, speech, gain_db):
    a = 10.0 ** (gain_db / 20.0)
    base = np.asarray(mf.extract(speech))
    truth = np.asarray(mf.extract((speech * a).astype(np.float32)))
    got = apply_gain(base, gain_db)
    assert got.shape == truth.shape and got.dtype == base.dtype
    # frames clear of the -100 dB floor in both (the floor clips differently, by design)
    clear = (base[:, :64] > -90).all(1) & (truth[:, :64] > -90).all(1)
    assert clear.mean() > 0.7
    d = np.abs(got - truth)[clear]
    # The scaled float32 samples round differently (6e-8 relative each), which moves the power of
    # the weakest bins by up to ~0.02 %; a wrong shift is whole decibels.
    assert d[:, :64].max() < 2e-3          # log-mel, dB
    assert d[:, 64:104].max() < 1e-2       # MFCC
    assert d[:, 104].max() < 1e-5          # log energy
    # the gain-free columns: pitch exactly, voicing and onset on (almost) every frame
    assert np.array_equal(got[:, 105:107], base[:, 105:107])
    assert np.mean(np.abs(truth[:, 105] - base[:, 105]) < 1e-4) > 0.98
    assert np.mean(np.abs(got[:, 107:] - truth[:, 107:]) < 1e-3) > 0.9
    # and a gain does move the level columns: a wrong sign or scale would fail above
    assert abs(float(np.median(got[clear, 64] - base[clear, 64])) - 8 * gain_db) < 1e-3


def test_silence_stays_silent_and_bad_shapes_are_refused(mf):
    silent = np.asarray(mf.extract(np.zeros(16000, np.float32)))
    for g in (-12.0, 12.0):
        out = apply_gain(silent, g)
        assert np.all(out[:, :64] == -100.0)
        assert np.allclose(out[:, 104], silent[:, 104], atol=1e-6)
    with pytest.raises(ValueError):
        apply_gain(np.zeros((10, 20), np.float32), 3.0)
