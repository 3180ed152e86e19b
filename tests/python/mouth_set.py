"""The mouth test set in Python (the C++ side: tests/stream/mouth_test_set.h, the same rules):
espeak-ng speaks syllable trains from phonemes, and the answer is read from the sound itself: a
syllable's vowel is where the 500-1500 Hz band is within 12 dB of the train's loudest, its
consonant the stretch between two vowels. Mouths are scored per 30 fps frame (offline) or as the
sequence of frames a VMC receiver got (live, where frames do not line up with the file)."""
import shutil
import subprocess

import numpy as np
import soundfile as sf

RATE = 16000


def have_espeak():
    return shutil.which("espeak-ng") is not None


def train(consonant, n):
    return "[[" + "".join(consonant + "A:" for _ in range(n)) + "]]"


def espeak(text, path, wpm=110):
    """espeak-ng (English voice) reads `text` into `path`; returns the samples at 16 kHz."""
    subprocess.run(["espeak-ng", "-v", "en", "-s", str(wpm), "-w", str(path), text], check=True, capture_output=True)
    a, rate = sf.read(str(path), dtype="float32")
    return resample(a, rate)


def resample(a, rate):
    if rate == RATE:
        return a
    t = np.arange(int(len(a) * RATE / rate)) / RATE
    return np.interp(t, np.arange(len(a)) / rate, a).astype(np.float32)


def vowel_band_db(pcm):
    frames = (3 * len(pcm) + 1599) // 1600
    win = np.hanning(480)
    out = np.empty(frames)
    for f in range(frames):
        c = round(f * RATE / 30)
        seg = np.zeros(480, np.float32)
        lo, hi = c - 240, c + 240
        src = pcm[max(lo, 0):min(hi, len(pcm))]
        seg[max(lo, 0) - lo: max(lo, 0) - lo + len(src)] = src
        spec = np.abs(np.fft.rfft(seg * win)) ** 2
        out[f] = 10 * np.log10(spec[16:49].sum() + 1e-12)
    return out


def syllables(pcm):
    """[(first, last)] frames of each vowel."""
    band = vowel_band_db(pcm)
    on = band > band.max() - 12
    runs, start = [], None
    for f, v in enumerate(list(on) + [False]):
        if v and start is None:
            start = f
        if not v and start is not None:
            runs.append((start, f - 1))
            start = None
    return runs


def score_frames(pcm, largest):
    """Per-frame largest vowel weights against the sound's own syllables: (syllables, opened,
    closures, closed, lowest per closure)."""
    s = syllables(pcm)
    at = lambda f: largest[f] if 0 <= f < len(largest) else 0.0
    opened = sum(max(at(f) for f in range(a, b + 1)) > 0.5 for a, b in s)
    lows = [min(at(f) for f in range(s[i - 1][1], s[i][0] + 1)) for i in range(1, len(s))]
    return len(s), opened, len(lows), sum(m < 0.1 for m in lows), lows


def score_sequence(largest):
    """A receiver's view: open runs (above 0.5; a new one only after the mouth fell below 0.25)
    and the lowest weight between two runs. Returns (runs, closures, closed, lowest per closure)."""
    runs, lows, cur, state = 0, [], 1.0, "closed"
    for w in largest:
        if state == "open":
            if w < 0.25:
                state, cur = "between", w
        else:
            cur = min(cur, w)
            if w > 0.5:
                if runs > 0:
                    lows.append(cur)
                runs += 1
                state, cur = "open", 1.0
    return runs, len(lows), sum(m < 0.1 for m in lows), lows
