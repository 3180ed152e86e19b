"""Gesture metrics on joint positions (T, J, 3) at 30 fps (metres, root heading frame).

- BeatAlign (AIST++ form): mean over kinematic beats of exp(-d² / 2σ²), d = time to the nearest
  audio onset, σ = 0.1 s. Kinematic beats are local minima of the mean joint speed that dip at
  least `min_dip` below the larger of the neighbouring maxima; no beats (a static pose) gives 0.
- L1 diversity: mean absolute deviation of every joint position from its mean over the clip (m).
- Speed ratio: mean joint speed of a motion over that of the ground truth.
- Hand acceleration p99: the 99th percentile of the hands' acceleration (m/s²), the shake measure.
- Speed following: the correlation of the windowed mean joint speed with the capture's (does the
  motion gesture where the speaker gestured and rest where they rested), beside the speed ratio,
  which only compares the average.
- Human-likeness proxies of the GENEA challenge (Kucherenko et al.): mean acceleration (m/s²) and
  mean jerk (m/s³) over every joint, reported as ratios to the capture's (1 = as smooth and as
  lively as the real motion; jerk far above 1 is shake), and the Hellinger distance between the
  generated and the captured per-joint speed histograms (0 = the same distribution, 1 = disjoint).
- FGD / Diversity: in the latent space of the motion autoencoder (fgd.py); `frechet` here.
"""
from __future__ import annotations

import numpy as np
from scipy import linalg
from scipy.ndimage import gaussian_filter1d


def joint_speed(pos: np.ndarray, fps: float = 30.0) -> np.ndarray:
    """(T, J, 3) -> (T-1,) mean joint speed (m/s)."""
    return np.linalg.norm(np.diff(pos, axis=0), axis=-1).mean(-1) * fps


def motion_beats(pos: np.ndarray, fps: float = 30.0, smooth: float = 1.0, min_dip: float = 0.02) -> np.ndarray:
    """Times (s) of kinematic beats: prominent minima of the smoothed mean joint speed."""
    v = joint_speed(pos, fps)
    if len(v) < 3:
        return np.zeros(0)
    v = gaussian_filter1d(v, smooth) if smooth > 0 else v
    beats = []
    for i in range(1, len(v) - 1):
        if v[i] < v[i - 1] and v[i] <= v[i + 1]:
            left, right = v[:i].max(), v[i + 1:].max()
            lo, hi = max(0, i - 15), min(len(v), i + 16)   # neighbouring maxima within 0.5 s
            peak = min(v[lo:i].max(), v[i + 1:hi].max())
            if peak - v[i] >= min_dip and min(left, right) > v[i]:
                beats.append((i + 1) / fps)   # speed sample i sits between frames i and i+1
    return np.asarray(beats)


def audio_onsets(audio16k: np.ndarray, sr: int = 16000) -> np.ndarray:
    import librosa
    return librosa.onset.onset_detect(y=np.asarray(audio16k, np.float32), sr=sr, units="time", backtrack=False)


def beat_align(motion_beat_times: np.ndarray, onset_times: np.ndarray, sigma: float = 0.1) -> float:
    if len(motion_beat_times) == 0 or len(onset_times) == 0:
        return 0.0
    d = np.abs(motion_beat_times[:, None] - onset_times[None, :]).min(1)
    return float(np.exp(-d ** 2 / (2 * sigma ** 2)).mean())


def l1_diversity(pos: np.ndarray) -> float:
    return float(np.abs(pos - pos.mean(0, keepdims=True)).mean())


def speed_ratio(pos: np.ndarray, ref: np.ndarray, fps: float = 30.0) -> float:
    ref_speed = joint_speed(ref, fps).mean()
    return float(joint_speed(pos, fps).mean() / max(ref_speed, 1e-9))


def hand_acc_p99(pos: np.ndarray, fps: float = 30.0, hands=(6, 10)) -> float:
    """99th percentile of the hands' acceleration (m/s²; fgd.EVAL_BONES indices): shake shows here
    first, where the mean speed barely moves."""
    if len(pos) < 3:
        return 0.0
    a = np.diff(pos[:, list(hands)], 2, axis=0) * fps * fps
    return float(np.percentile(np.linalg.norm(a, axis=-1), 99))


def mean_acceleration(pos: np.ndarray, fps: float = 30.0) -> float:
    """Mean magnitude of every joint's acceleration (m/s²), second differences at `fps`."""
    if len(pos) < 3:
        return 0.0
    return float(np.linalg.norm(np.diff(pos, 2, axis=0), axis=-1).mean() * fps ** 2)


def mean_jerk(pos: np.ndarray, fps: float = 30.0) -> float:
    """Mean magnitude of every joint's jerk (m/s³), third differences at `fps`."""
    if len(pos) < 4:
        return 0.0
    return float(np.linalg.norm(np.diff(pos, 3, axis=0), axis=-1).mean() * fps ** 3)


def speed_hellinger(pos: np.ndarray, ref: np.ndarray, fps: float = 30.0, bins: int = 32) -> float:
    """Hellinger distance between the joint-speed histograms of `pos` and `ref`, per joint on bins
    spanning the capture's speeds (the top bin takes everything faster), averaged over joints."""
    if len(pos) < 2 or len(ref) < 2:
        return 1.0
    v = np.linalg.norm(np.diff(pos, axis=0), axis=-1) * fps   # (T-1, J)
    r = np.linalg.norm(np.diff(ref, axis=0), axis=-1) * fps
    out = []
    for j in range(r.shape[1]):
        top = max(float(np.percentile(r[:, j], 99.5)), 1e-6)
        edges = np.linspace(0.0, top, bins)
        hp = np.bincount(np.searchsorted(edges, v[:, j], side="right") - 1, minlength=bins)[:bins].astype(float)
        hr = np.bincount(np.searchsorted(edges, r[:, j], side="right") - 1, minlength=bins)[:bins].astype(float)
        hp /= hp.sum()
        hr /= hr.sum()
        bc = np.sqrt(hp * hr).sum()   # Bhattacharyya coefficient
        out.append(np.sqrt(max(0.0, 1.0 - bc)))
    return float(np.mean(out))


def speed_follow(pos: np.ndarray, ref: np.ndarray, fps: float = 30.0, window_s: float = 2.0) -> float:
    """Whether a motion moves when the capture moves and rests when it rests, whatever its tempo:
    the Pearson correlation of the two mean joint speeds over consecutive 2-s windows (gesture
    phrases and the pauses between them). 1 = follows the capture's phrasing, 0 = unrelated (a
    random clip, or a motion that never changes pace); NaN under three windows."""
    w = max(1, int(round(window_s * fps)))
    n = (min(len(pos), len(ref)) - 1) // w
    if n < 3:
        return float("nan")
    a = joint_speed(pos[: n * w + 1], fps)[: n * w].reshape(n, w).mean(1)
    b = joint_speed(ref[: n * w + 1], fps)[: n * w].reshape(n, w).mean(1)
    if a.std() < 1e-9 or b.std() < 1e-9:
        return 0.0
    return float(np.corrcoef(a, b)[0, 1])


def frechet(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to feature rows of a and b."""
    mu1, mu2 = a.mean(0), b.mean(0)
    s1, s2 = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    s1, s2 = np.atleast_2d(s1), np.atleast_2d(s2)
    eps = np.eye(len(s1)) * 1e-9   # a constant motion (mean pose) has a singular covariance
    with np.errstate(all="ignore"):
        covmean = linalg.sqrtm((s1 + eps) @ (s2 + eps))
    if not np.isfinite(covmean).all():
        covmean = np.zeros_like(s1)
    covmean = covmean.real
    return float(max(((mu1 - mu2) ** 2).sum() + np.trace(s1 + s2 - 2 * covmean), 0.0))


def diversity(feats: np.ndarray, pairs: int = 500, seed: int = 0) -> float:
    """Mean L2 distance between random pairs of latent features (MMoFusion: 500 samples)."""
    if len(feats) < 2:
        return 0.0
    rng = np.random.default_rng(seed)
    i = rng.integers(0, len(feats), pairs)
    j = (i + rng.integers(1, len(feats), pairs)) % len(feats)
    return float(np.linalg.norm(feats[i] - feats[j], axis=1).mean())
