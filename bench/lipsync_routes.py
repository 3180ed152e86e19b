"""The two lip-sync routes measured on the mouth test set (docs/face.md, "Choosing the route").

  spectral     motus's causal classifier (runtime/stream/lipsync.h), through `motus render --out-face`
  pocketsphinx phonemes from PocketSphinx's allphone decoder (the `pocketsphinx` wheel and its
               en-us model; not a motus dependency: `pip install pocketsphinx` to run this part),
               mapped to mouths per 30 fps frame: closed for P B M and silence, narrow for F V TH
               and sibilants, open for vowels

For each espeak-ng voice and rate, the pa / ma / ba trains are scored as the tests score them
(tests/python/mouth_set.py): closures below 0.1 out of the consonants. Then PocketSphinx's speed on
real speech, and how late its incremental decoder reports a phone after the phone has ended (the
live mouth has 90 ms from capture to the wire in all).

  .venv/bin/python bench/lipsync_routes.py [SPEECH.wav]
"""
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
import mouth_set as M  # noqa: E402

MOTUS = str(ROOT / "build" / "bin" / "motus")
VOICES = ["en", "en-us", "en+f3", "en+m3"]
RATES = [90, 110, 150, 180]

try:
    from pocketsphinx import Decoder, get_model_path
except ImportError:
    Decoder = None

VOWELS = set("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
CLOSED = {"P", "B", "M", "SIL"}
NARROW = {"F", "V", "S", "Z", "SH", "ZH", "TH", "DH"}


def sphinx():
    m = get_model_path()
    return Decoder(hmm=os.path.join(m, "en-us/en-us"), allphone=os.path.join(m, "en-us/en-us-phone.lm.bin"),
                   lw=2.0, pip=0.3, beam=1e-20, pbeam=1e-20, logfn=os.devnull)


def sphinx_phones(d, pcm):
    d.start_utt()
    d.process_raw((np.clip(pcm, -1, 1) * 32767).astype(np.int16).tobytes(), full_utt=True)
    d.end_utt()
    return [(s.word, s.start_frame, s.end_frame) for s in d.seg()]


def sphinx_track(pcm, segs):
    w = np.zeros((3 * len(pcm) + 1599) // 1600)
    for ph, a, b in segs:  # 100 fps segments onto 30 fps frames
        v = 0.8 if ph in VOWELS else 0.0 if ph in CLOSED or ph.startswith("+") else 0.15 if ph in NARROW else 0.3
        w[int(a * 0.3): int(b * 0.3 + 0.999) + 1] = v
    return w


def spectral_track(pcm, tmp):
    wav, csv = os.path.join(tmp, "t.wav"), os.path.join(tmp, "t.csv")
    sf.write(wav, pcm, M.RATE, subtype="PCM_16")
    subprocess.run([MOTUS, "render", "--audio", wav, "--out-face", csv, "--steps", "2"], check=True, capture_output=True)
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    return np.max(np.stack([rows[v] for v in "AIUEO"]), axis=0)


def main():
    d = sphinx() if Decoder else None
    passed = {"spectral": 0, "pocketsphinx": 0}
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        print("voice  wpm  | " + " | ".join(f"{c}a spectral / sphinx" for c in "pmb"))
        for voice in VOICES:
            for wpm in RATES:
                cells = []
                for c in "pmb":
                    path = os.path.join(tmp, "e.wav")
                    subprocess.run(["espeak-ng", "-v", voice, "-s", str(wpm), "-w", path, M.train(c, 10)], check=True)
                    a, r = sf.read(path, dtype="float32")
                    pcm = M.resample(a, r)
                    total += 1
                    cell = []
                    for name, track in (("spectral", lambda: spectral_track(pcm, tmp)),
                                        ("pocketsphinx", (lambda: sphinx_track(pcm, sphinx_phones(d, pcm))) if d else None)):
                        if track is None:
                            cell.append("-")
                            continue
                        _, _, closures, closed, _ = M.score_frames(pcm, track())
                        passed[name] += closed * 10 >= closures * 8
                        cell.append(f"{closed}/{closures}")
                    cells.append(f"{cell[0]:>5} / {cell[1]:<5}")
                print(f"{voice:6} {wpm:4} | " + " | ".join(cells))
    print(f"trains with >= 8 of 10 closures: spectral {passed['spectral']} of {total}, pocketsphinx "
          + (f"{passed['pocketsphinx']} of {total}" if d else "not installed"))
    if not d or len(sys.argv) < 2:
        return
    a, r = sf.read(sys.argv[1], dtype="float32")
    pcm = M.resample(a if a.ndim == 1 else a.mean(axis=1), r)
    t0 = time.process_time()
    segs = sphinx_phones(d, pcm)
    cpu = time.process_time() - t0
    print(f"pocketsphinx on {sys.argv[1]}: {len(pcm) / M.RATE:.1f} s in {cpu:.2f} s of CPU (x{cpu / (len(pcm) / M.RATE):.3f} real time), {len(segs)} phones")
    # Live: 100 ms chunks, no end of utterance: when is each phone first reported, after it ended?
    live = sphinx()
    live.start_utt()
    raw = (np.clip(pcm, -1, 1) * 32767).astype(np.int16)
    lags, seen = [], 0
    for i in range(0, len(raw), 1600):
        live.process_raw(raw[i:i + 1600].tobytes(), False, False)
        segs = list(live.seg())
        lags += [(i + 1600) / M.RATE - s.end_frame / 100.0 for s in segs[seen:]]
        seen = max(seen, len(segs))
    live.end_utt()
    if lags:
        print(f"pocketsphinx live (100 ms chunks): a phone is first reported p50 {np.median(lags) * 1e3:.0f} / p95 "
              f"{np.quantile(lags, 0.95) * 1e3:.0f} ms after it ends ({len(lags)} phones)")


if __name__ == "__main__":
    main()
