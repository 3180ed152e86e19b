import numpy as np
import torch

from motus_train import fgd, metrics as M
from motus_train.eval import baseline_crossfade, baseline_plan


def wavy(t=300, seed=0, hz=1.5):
    rng = np.random.default_rng(seed)
    tt = np.arange(t)[:, None, None] / 30.0
    base = rng.normal(0, 0.2, (1, 11, 3))
    return base + 0.05 * np.sin(2 * np.pi * hz * tt + rng.uniform(0, 6, (1, 11, 3)))


def test_identical_motion_gives_fgd_near_zero_and_shifted_does_not():
    torch.manual_seed(0)
    ae = fgd.MotionAE()
    a = wavy(600)
    za = fgd.latents(ae, a)
    zb = fgd.latents(ae, a + 0.3)
    shifted = M.frechet(za, zb)
    assert shifted > 0
    assert M.frechet(za, za) < 1e-6 * shifted


def test_static_pose_has_low_beat_align():
    onsets = np.arange(0.25, 10, 0.5)
    static = np.repeat(wavy(1)[:1], 300, 0)
    assert M.beat_align(M.motion_beats(static), onsets) == 0.0
    # motion that stops exactly at the onsets aligns well
    t = np.arange(300) / 30.0
    amp = np.abs(np.sin(np.pi * (t - 0.25) / 0.5))[:, None, None]
    pos = np.cumsum(amp * 0.02 * np.ones((300, 11, 3)), 0)
    assert M.beat_align(M.motion_beats(pos), onsets) > 0.8


def test_l1_div_speed_ratio_and_diversity():
    a = wavy(300)
    assert M.l1_diversity(np.repeat(a[:1], 50, 0)) < 1e-12
    assert abs(M.speed_ratio(a, a) - 1.0) < 1e-9
    b = a.mean(0) + 0.5 * (a - a.mean(0))
    assert abs(M.speed_ratio(b, a) - 0.5) < 1e-6
    assert M.diversity(np.zeros((10, 4))) == 0.0 and M.diversity(np.eye(4)) > 1.0


def test_crossfade_of_equal_windows_is_identity():
    total, window = 700, 300
    x = np.random.default_rng(0).normal(size=(total, 5)).astype(np.float32)
    starts = baseline_plan(total, window, 30)
    assert starts[0] == 0 and starts[-1] + window == total
    out = baseline_crossfade([x[s:s + window] for s in starts], starts, total, 30)
    np.testing.assert_allclose(out, x, atol=1e-5)


def test_hand_acc_p99_is_the_analytic_acceleration():
    # Hands on a circle of radius r at f Hz accelerate at r (2 pi f)^2 everywhere; a static pose at 0.
    t = np.arange(600) / 30.0
    pos = np.zeros((600, 11, 3))
    r, f = 0.2, 1.0
    pos[:, [6, 10], 0] = (r * np.cos(2 * np.pi * f * t))[:, None]
    pos[:, [6, 10], 1] = (r * np.sin(2 * np.pi * f * t))[:, None]
    want = r * (2 * np.pi * f) ** 2
    assert abs(M.hand_acc_p99(pos) - want) < 0.02 * want  # finite differences at 30 fps: < 2% low
    assert M.hand_acc_p99(np.zeros((100, 11, 3))) == 0.0
    shaky = pos.copy()
    shaky[::2, 6, 2] += 0.01  # 1 cm frame-to-frame shake: 2 cm * 900 = 18 m/s² per frame
    assert M.hand_acc_p99(shaky) > 10 * want / 8


def test_acceleration_and_jerk_are_the_analytic_ones():
    # Every joint on a circle of radius r at f Hz: |a| = r w^2, |j| = r w^3 (w = 2 pi f).
    t = np.arange(900) / 30.0
    pos = np.zeros((900, 11, 3))
    r, f = 0.1, 0.5
    w = 2 * np.pi * f
    pos[..., 0] = (r * np.cos(w * t))[:, None]
    pos[..., 1] = (r * np.sin(w * t))[:, None]
    assert abs(M.mean_acceleration(pos) - r * w ** 2) < 0.01 * r * w ** 2
    assert abs(M.mean_jerk(pos) - r * w ** 3) < 0.02 * r * w ** 3
    assert M.mean_jerk(np.zeros((50, 11, 3))) == 0.0
    shaky = pos + np.random.default_rng(1).normal(0, 0.002, pos.shape)  # 2 mm of jitter
    assert M.mean_jerk(shaky) > 5 * M.mean_jerk(pos)


def test_speed_hellinger_separates_speed_distributions():
    rng = np.random.default_rng(0)
    ref = np.cumsum(rng.normal(0, 0.01, (600, 11, 3)), axis=0)
    same = np.cumsum(rng.normal(0, 0.01, (600, 11, 3)), axis=0)   # another draw, same speeds
    slow = np.cumsum(rng.normal(0, 0.004, (600, 11, 3)), axis=0)
    assert M.speed_hellinger(ref, ref) < 1e-6
    h_same, h_slow = M.speed_hellinger(same, ref), M.speed_hellinger(slow, ref)
    assert h_same < 0.15 < h_slow <= 1.0
    assert M.speed_hellinger(np.zeros_like(ref), ref) > 0.9   # a statue: all mass in the lowest bin


def test_speed_follow_is_the_phrasing_not_the_tempo():
    # gesture phrases and rests: 2-s windows alternately moving and still, in a random order
    rng = np.random.default_rng(3)
    on = np.repeat(rng.integers(0, 2, 15), 60).astype(float)[:, None, None]   # 30 s at 30 fps
    rest = np.repeat(wavy(len(on), seed=1)[:1], len(on), 0)
    gesture = 0.05 * np.sin(2 * np.pi * 1.5 * np.arange(len(on)) / 30.0)[:, None, None]
    ref = rest + on * gesture
    slower = rest + 0.3 * on * gesture                          # same phrasing, 0.3x the speed
    assert M.speed_follow(ref, ref) > 0.999 and M.speed_follow(slower, ref) > 0.99
    assert M.speed_ratio(slower, ref) < 0.35                      # which the speed ratio calls a miss
    flipped = rest + (1 - on) * gesture
    assert M.speed_follow(flipped, ref) < -0.9                    # moving where the speaker rests
    assert M.speed_follow(np.repeat(ref[:1], len(on), 0), ref) == 0.0   # a statue follows nothing
    assert np.isnan(M.speed_follow(ref[:150], ref[:150]))        # under three windows: no figure
