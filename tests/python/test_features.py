"""The C++ feature extractor (through its binding) against librosa on real speech, and the
binding against the `motus features` CLI.

Tolerance: log-mel 1e-4 dB and MFCC 1e-4 + 1e-6 * |value| (absolute). Both sides evaluate the
same definition (runtime/stream/FEATURES.md) in float64 on the same float32 samples; what is
left is the C++ side's float32 output rounding (half an ulp: 4e-6 dB for log-mel near +20 dB,
3e-5 for MFCC values near 800) and librosa's float32 filterbank weights (1e-7 relative, 5e-7 dB).
A definition error (window, centring, mel scale, normalisation, DCT) shows up as 0.1 dB or more.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import librosa
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "training"))
from motus_train.native import load_native  # noqa: E402

BUILD = Path(os.environ.get("MOTUS_BUILD", Path(__file__).resolve().parents[2] / "build"))
SPEECH = REPO.parent / "shared" / "data" / "paired" / "beat2" / "2_scott_0_1_1.wav"  # float32 WAV, 64 s
SAMPLE = REPO / "assets" / "samples" / "beat2_scott_excerpt.wav"


@pytest.fixture(scope="module")
def mf():
    os.environ.setdefault("MOTUS_BUILD", str(BUILD))
    return load_native("features")  # ImportError (a failure, not a skip) when it is not built


@pytest.fixture(scope="module")
def speech(mf):
    assert SPEECH.exists(), f"real speech missing: {SPEECH}"
    x = mf.load_audio(str(SPEECH))
    assert x.dtype == np.float32 and x.ndim == 1 and len(x) > 60 * 16000
    return x


def librosa_reference(x: np.ndarray, frames: int):
    """librosa log-mel and MFCC at motus frame centres round(i * 16000 / 30).

    librosa needs an integer hop; the motus centres repeat every 3 frames (1600 samples), so
    each residue class i % 3 is one librosa STFT with hop 1600 on a shifted signal.
    """
    y = np.pad(x.astype(np.float64), 256)  # center=True padding (zeros), done once for all three
    power = np.zeros((frames, 257))
    for r in range(3):
        c0 = (r * 3200 + 3) // 6
        S = np.abs(librosa.stft(y[c0:], n_fft=512, hop_length=1600, win_length=400, window="hann", center=False)) ** 2
        idx = np.arange(r, frames, 3)
        power[idx] = S.T[: len(idx)]
    mel = librosa.feature.melspectrogram(S=power.T, sr=16000, n_fft=512, n_mels=64, fmin=0, fmax=8000, htk=False,
                                         norm="slaney")
    logmel = librosa.power_to_db(mel, ref=1.0, amin=1e-10, top_db=None)
    mfcc = librosa.feature.mfcc(S=logmel, n_mfcc=40, dct_type=2, norm="ortho")
    return logmel.T, mfcc.T


def test_module_contract(mf):
    assert mf.VERSION >= 1
    assert (mf.DIM, mf.FPS, mf.SAMPLE_RATE) == (109, 30, 16000)
    assert mf.frame_count(16000) == 30 and mf.frame_count(0) == 0


def test_logmel_and_mfcc_match_librosa_on_real_speech(mf, speech):
    F = mf.extract(speech)
    assert F.shape == (mf.frame_count(len(speech)), 109) and F.dtype == np.float32
    logmel, mfcc = librosa_reference(speech, F.shape[0])
    # Real speech, not silence: a wide dynamic range is exercised.
    assert logmel.max() > 10 and np.median(logmel) > -60
    np.testing.assert_allclose(F[:, :64], logmel, rtol=0, atol=1e-4)
    np.testing.assert_allclose(F[:, 64:104], mfcc, rtol=1e-6, atol=1e-4)


def test_onset_matches_librosa_flux_definition(mf, speech):
    F = mf.extract(speech[: 16000 * 10])
    logmel, _ = librosa_reference(speech[: 16000 * 10], F.shape[0])
    flux = np.maximum(0.0, np.diff(logmel, axis=0)).mean(axis=1)
    np.testing.assert_allclose(F[1:, 108], flux, rtol=1e-5, atol=1e-4)
    assert F[0, 108] == 0


def test_pitch_agrees_with_pyin(mf, speech):
    x = speech[: 16000 * 20]
    F = mf.extract(x)
    voiced = F[:, 105] > 0
    assert 0.3 < voiced.mean() < 0.95
    ours = np.exp(np.median(F[voiced, 105]))
    f0, flag, _ = librosa.pyin(x.astype(np.float64), fmin=50, fmax=500, sr=16000, frame_length=1024, hop_length=160)
    theirs = np.nanmedian(f0[flag])
    assert abs(ours / theirs - 1) < 0.1, (ours, theirs)


def test_binding_equals_cli(mf, tmp_path):
    motus = BUILD / "bin" / "motus"
    assert motus.exists(), f"{motus} not built"
    out = tmp_path / "f.npy"
    r = subprocess.run([str(motus), "features", "--audio", str(SAMPLE), "--out", str(out), "--chunk", "777"],
                       capture_output=True, text=True, check=True)
    line = r.stdout.strip()
    assert line.count("\n") == 0 and "540 frames x 109 dims, 18.00 s of audio" in line, line
    cli = np.load(out)
    py = mf.extract(mf.load_audio(str(SAMPLE)))
    assert cli.dtype == np.float32 and cli.shape == py.shape == (540, 109)
    assert np.array_equal(cli, py), np.abs(cli - py).max()


def test_streaming_binding_equals_whole(mf):
    x = mf.load_audio(str(SAMPLE))[: 16000 * 4]
    fx = mf.FeatureExtractor()
    parts = []
    for i in range(0, len(x), 333):
        fx.push(x[i:i + 333])
        parts.append(fx.pop())
    fx.finish()
    parts.append(fx.pop())
    assert np.array_equal(np.concatenate(parts), mf.extract(x))
    assert mf.FeatureExtractor.lookahead_samples == mf.LOOKAHEAD_SAMPLES == 496


def test_load_audio_resamples_and_rejects_bad_files(mf, tmp_path):
    import soundfile as sf
    t = np.arange(44100) / 44100
    stereo = np.stack([0.5 * np.sin(2 * np.pi * 440 * t)] * 2, axis=1)
    p = tmp_path / "tone.flac"
    sf.write(p, stereo, 44100)
    x = mf.load_audio(str(p))
    assert abs(len(x) - 16000) <= 16
    spectrum = np.abs(np.fft.rfft(x[1000:15000]))
    assert abs(np.argmax(spectrum) * 16000 / 14000 - 440) < 3
    bad = tmp_path / "text.wav"
    bad.write_text("not audio")
    with pytest.raises(ValueError, match="text.wav: not a readable audio file"):
        mf.load_audio(str(bad))
    with pytest.raises(ValueError, match="NaN"):
        mf.extract(np.array([0.0, np.nan, 0.0], dtype=np.float32))
