import json
import numpy as np
import pytest
import torch

from motus_train import corpus
from motus_train.audio_gain import apply_gain
from motus_train.config import tiny_config
from motus_train.diffusion import Schedule
from motus_train.losses import diffusion_loss
from motus_train.model import MMoFusion
from motus_train.train import step_loss, to_torch
from motus_train.windows import MaskSettings, WindowSampler, compute_stats, downsample


def test_masked_parts_excluded_from_loss():
    g = torch.Generator().manual_seed(0)
    pred = torch.randn(2, 20, 6, generator=g, requires_grad=True)
    target = torch.randn(2, 20, 6, generator=g)
    w = torch.ones(2, 20, 6)
    w[:, :, 3:] = 0
    l1, _ = diffusion_loss(pred, target, w)
    t2 = target.clone()
    t2[:, :, 3:] += 100.0
    l2, _ = diffusion_loss(pred, t2, w)
    assert torch.allclose(l1, l2)
    l1.backward()
    assert torch.all(pred.grad[:, :, 3:] == 0) and torch.any(pred.grad[:, :, :3] != 0)
    l3, _ = diffusion_loss(pred, t2, torch.ones_like(w))
    assert l3 > l1 * 10


def test_loss_terms_weights():
    pred = torch.zeros(1, 5, 1)
    target = torch.arange(5.0).view(1, 5, 1) ** 2   # accelerating
    total, parts = diffusion_loss(pred, target, torch.ones_like(pred))
    assert parts["acc"] > 0 and parts["vel"] > 0
    assert abs(float(total) - (parts["huber"] + 0.1 * parts["vel"] + 0.01 * parts["acc"])) < 1e-5


def test_downsampling_recomputes_rates():
    rep = np.zeros((40, 12), np.float32)
    rep[:, 1] = 3.0          # constant XZ velocity column
    rep[:, 5] = np.arange(40)  # a state column
    out = downsample(rep, 4, 10, 2)
    assert np.allclose(out[:, 1], 6.0)       # twice the displacement per (nominal 30 fps) frame
    assert np.allclose(out[:, 5], 4 + 2 * np.arange(10))


def test_sampler_style_dropout_and_masks():
    cfg = tiny_config()
    c = corpus.synthetic(frames=120)
    stats = compute_stats(c.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
    ws = WindowSampler(c.train, stats, cfg.column_part, speech=True, style_dropout=0.1, seed=0)
    keeps = np.concatenate([ws.batch(frames=40, batch_size=50)["keep"] for _ in range(20)])
    assert 0.05 < 1 - keeps.mean() < 0.16
    b = ws.batch(frames=40, batch_size=30)
    assert b["x0"].shape == (30, 40, cfg.rep_dim) and b["audio_present"].all()
    pre = WindowSampler(c.train, stats, cfg.column_part, speech=False, seed=1,
                        masks=MaskSettings(part_mask_p=1.0, time_mask_p=1.0))
    b = pre.batch(frames=40, batch_size=30)
    assert not b["audio_present"].any()
    assert b["visible"].mean() < 1.0   # random LMM masks hide some parts of x_t
    # without random masks every part is visible, also parts the capture lacks (face, legs of
    # clip 2): inference runs with V = 1, so training must not see their empty tokens otherwise
    plain = WindowSampler([c.train[2]], stats, cfg.column_part, speech=False, seed=3,
                          masks=MaskSettings(part_mask_p=0, time_mask_p=0))
    assert plain.batch(frames=40, batch_size=4)["visible"].all()
    # captures without legs (synthetic clip 2) never put loss on leg columns
    legs = np.isin(np.asarray(cfg.column_part), [6, 7])
    ws_legless = WindowSampler([c.train[2]], stats, cfg.column_part, speech=True, seed=2)
    assert not c.train[2].parts[6]
    assert ws_legless.batch(frames=40, batch_size=4)["weight"][:, :, legs].sum() == 0


def tiny_speech_batch(frames: int, batch_size: int, **masks):
    """(tiny config, a seeded batch of paired windows from a synthetic corpus)."""
    torch.manual_seed(0)
    cfg = tiny_config()
    c = corpus.synthetic(n_clips=2, frames=60)
    stats = compute_stats(c.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
    ws = WindowSampler(c.train, stats, cfg.column_part, speech=True, style_dropout=0.0, seed=0,
                       masks=MaskSettings(time_mask_p=0, **masks))
    return cfg, to_torch(ws.batch(frames=frames, batch_size=batch_size))


def test_tiny_overfit_loss_falls():
    cfg, batch = tiny_speech_batch(48, 8, known_p=0.0, part_mask_p=0)
    m = MMoFusion(cfg)
    opt = torch.optim.Adam(m.parameters(), lr=3e-3)
    s = Schedule.cosine(cfg.diffusion_steps)
    gen = lambda: torch.Generator().manual_seed(5)
    with torch.no_grad():
        first = float(step_loss(m, s, batch, gen())[0])
    for _ in range(60):
        loss, _ = step_loss(m, s, batch, gen())
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        last = float(step_loss(m, s, batch, gen())[0])
    assert last < 0.5 * first, (first, last)


def test_stats_balance_sources_not_frames():
    # 10000 frames of a near-still source must not set the scale for 100 frames of a moving one:
    # frame-weighted, the moving source would sit at ~±28σ (the BEAT2-under-Bandai failure)
    from motus_train.windows import Clip
    rng = np.random.default_rng(0)
    still = Clip("still", "big", rng.normal(0, 0.01, (10000, 4)).astype(np.float32), np.ones(1, bool), 0, 0)
    moving = Clip("moving", "small", rng.normal(0, 0.5, (100, 4)).astype(np.float32), np.ones(1, bool), 0, 0)
    col = np.zeros(4, int)
    bal = compute_stats([still, moving], 4, col, 3)
    frame = compute_stats([still, moving], 4, col, 3, balance=False)
    z_bal = np.abs((moving.rep - bal["motion_mean"]) / bal["motion_std"]).max()
    z_frame = np.abs((moving.rep - frame["motion_mean"]) / frame["motion_std"]).max()
    assert z_frame > 20 and z_bal < 6
    assert np.all(bal["motion_std"] >= 0.05 - 1e-7)   # the floor


def _tpose_stats():
    from motus_train import representation as R
    mean = np.zeros(R.REP_DIM, np.float32)
    for b in range(R.N_BONES):
        mean[R.ROT6D_COLUMN[b]:R.ROT6D_COLUMN[b] + 6] = [1, 0, 0, 0, 1, 0]   # identity rotations
    mean[3] = 1.0
    return mean, np.full(R.REP_DIM, 0.1, np.float32)


def test_position_loss_sees_a_one_frame_arm_jump():
    from motus_train import representation as R, skeleton as sk
    from motus_train.losses import PositionLoss
    mean, std = _tpose_stats()
    pl = PositionLoss(mean, std, 1.0, 1.0)
    x0 = torch.zeros(1, 10, R.REP_DIM)
    w = torch.ones_like(x0)
    col = R.ROT6D_COLUMN[sk.canonical().index("LeftUpperArm")] + 1    # swing the upper arm (c0.y)
    spike, offset = x0.clone(), x0.clone()
    spike[0, 5, col] = 5.0            # one frame, 0.5 in 6D units
    offset[0, :, col] = 5.0           # every frame: a pose error, but no jump
    _, p0 = pl(x0, x0, w)
    _, ps = pl(spike, x0, w)
    _, po = pl(offset, x0, w)
    assert p0["pos"] == 0 and p0["pvel"] == 0
    assert po["pos"] > 0 and po["pvel"] < 1e-6
    assert ps["pvel"] > 0 and ps["pvel"] > ps["pos"]   # a jump costs twice, once in and once out


def test_speed_cap_costs_only_what_moves_faster_than_the_capture_and_slows_it():
    from motus_train import representation as R, skeleton as sk
    from motus_train.losses import PositionLoss
    mean, std = _tpose_stats()
    pl = PositionLoss(mean, std, 0.0, 0.0, w_speed_cap=1.0)
    col = R.ROT6D_COLUMN[sk.canonical().index("LeftUpperArm")] + 1
    ramp = torch.linspace(0, 4.0, 12)
    capture = torch.zeros(1, 12, R.REP_DIM)
    capture[0, :, col] = ramp                      # the capture swings the arm at a steady rate
    w = torch.ones_like(capture)
    slower, faster = capture.clone(), capture.clone()
    slower[0, :, col] = 0.5 * ramp
    faster[0, :, col] = 0.0
    faster[0, 6:, col] = 4.0 * torch.linspace(0, 1, 6)   # the same swing in half the frames
    target = torch.zeros_like(capture)             # the ceiling comes from the capture, not the target
    assert pl(slower, target, w, capture=capture)[1]["speed_excess"] == 0
    assert pl(capture, target, w, capture=capture)[1]["speed_excess"] < 1e-4
    pred = faster.clone().requires_grad_(True)
    loss, parts = pl(pred, target, w, capture=capture)
    assert parts["speed_excess"] > 1e-3
    loss.backward()
    assert torch.isfinite(pred.grad).all()
    # A step down the swing column's gradient slows the fast swing: the excess shrinks. (Along
    # the other bones' columns the hinge sits on its kink, where every joint still in the capture
    # stays at its ceiling of zero.)
    with torch.no_grad():
        step = torch.zeros_like(pred)
        step[0, :, col] = pred.grad[0, :, col] / pred.grad[0, :, col].abs().max()
        stepped = pred - 0.5 * step
    assert pl(stepped, target, w, capture=capture)[1]["speed_excess"] < parts["speed_excess"]
    # With a margin of 2.5 the same swing is within the ceiling.
    loose = PositionLoss(mean, std, 0.0, 0.0, w_speed_cap=1.0, speed_cap_margin=2.5)
    assert loose(faster, target, w, capture=capture)[1]["speed_excess"] < 1e-4


def test_speed_distribution_distance_is_w1_over_the_mean_and_ignores_invalid_frames():
    from motus_train.losses import speed_distribution_distance
    g = torch.Generator().manual_seed(0)
    vel = torch.randn(3, 20, 4, 3, generator=g)
    valid = torch.ones(3, 20, 4)
    assert float(speed_distribution_distance(vel, vel, valid)) < 1e-6
    # Every speed twice the reference's: W1 is the reference's mean speed, so the distance is 1
    # (up to the 1e-3 floor in the scale).
    assert abs(float(speed_distribution_distance(2 * vel, vel, valid)) - 1.0) < 2e-3
    # Frames shuffled in time have the same distribution: the term sees the spread, not the timing.
    perm = torch.randperm(20, generator=g)
    assert float(speed_distribution_distance(vel[:, perm], vel, valid)) < 1e-6
    # Frames marked invalid do not count, whatever they hold.
    valid[:, :5] = 0
    junk = vel.clone()
    junk[:, :5] = 100.0
    assert float(speed_distribution_distance(junk, vel, valid)) < 1e-6
    # A joint with too few valid frames is left out rather than scored on a handful.
    sparse = torch.zeros(3, 20, 4)
    sparse[0, :3] = 1
    assert float(speed_distribution_distance(2 * vel, vel, sparse)) == 0.0


def test_speed_distribution_per_speaker_matches_each_speaker_to_its_own_capture():
    from motus_train.losses import grouped_speed_distribution_distance, speed_distribution_distance
    g = torch.Generator().manual_seed(1)
    slow = 0.2 * torch.randn(2, 30, 3, 3, generator=g)
    fast = 2.0 * torch.randn(2, 30, 3, 3, generator=g)
    ref = torch.cat([slow, fast])                       # windows 0-1 the slow speaker, 2-3 the fast one
    swapped = torch.cat([fast, slow])                  # each speaker moves as the other did
    valid = torch.ones(4, 30, 3)
    who = torch.tensor([0, 0, 1, 1])
    # Pooled over the batch the two distributions are the same: the swap goes unseen.
    assert float(speed_distribution_distance(swapped, ref, valid)) < 1e-6
    # Per speaker it is a large distance, and the right motion is none.
    assert float(grouped_speed_distribution_distance(swapped, ref, valid, who)) > 0.5
    assert float(grouped_speed_distribution_distance(ref, ref, valid, who)) < 1e-6
    # One speaker alone: the grouped distance is the plain one.
    one = torch.zeros(4, dtype=torch.long)
    assert abs(float(grouped_speed_distribution_distance(swapped, ref, valid, one))
               - float(speed_distribution_distance(swapped, ref, valid))) < 1e-6


def test_speed_hist_term_only_at_low_noise_and_it_widens_a_narrowed_spread():
    from motus_train import representation as R, skeleton as sk
    from motus_train.losses import PositionLoss
    mean, std = _tpose_stats()
    col = R.ROT6D_COLUMN[sk.canonical().index("LeftUpperArm")] + 1
    # The capture swings fast then holds; the prediction moves at the same mean rate throughout.
    capture = torch.zeros(2, 16, R.REP_DIM)
    capture[:, :8, col] = torch.linspace(0, 4.0, 8)
    capture[:, 8:, col] = 4.0
    even = torch.zeros_like(capture)
    even[:, :, col] = torch.linspace(0, 4.0, 16)
    w = torch.ones_like(capture)
    pl = PositionLoss(mean, std, 0.0, 0.0, w_speed_hist=1.0, speed_hist_t_max=150)
    _, hi = pl(even, capture, w, capture=capture, t=torch.tensor([500, 999]))
    assert "speed_hist" not in hi                       # noisy steps: a blur may move slower
    pred = even.clone().requires_grad_(True)
    loss, parts = pl(pred, capture, w, capture=capture, t=torch.tensor([0, 143]))
    assert parts["speed_hist"] > 0.05
    assert float(pl(capture, capture, w, capture=capture, t=torch.tensor([0, 143]))[1]["speed_hist"]) < 1e-4
    # Restricted to one speaker: the other speaker's windows are not scored.
    only1 = PositionLoss(mean, std, 0.0, 0.0, w_speed_hist=1.0, speed_hist_t_max=150, speed_hist_identities=[1])
    low = torch.tensor([0, 143])
    assert "speed_hist" not in only1(even, capture, w, capture=capture, identity=torch.tensor([0, 0]), t=low)[1]
    assert abs(only1(even, capture, w, capture=capture, identity=torch.tensor([1, 1]), t=low)[1]["speed_hist"]
               - parts["speed_hist"]) < 1e-6
    loss.backward()
    assert torch.isfinite(pred.grad).all() and pred.grad.abs().sum() > 0
    with torch.no_grad():
        stepped = pred - 0.02 * pred.grad / pred.grad.abs().max()
    assert pl(stepped, capture, w, capture=capture, t=torch.tensor([0, 143]))[1]["speed_hist"] < parts["speed_hist"]


def test_speed_hist_smoothing_measures_the_prediction_as_the_runtime_publishes_it():
    import math
    from motus_train import representation as R, skeleton as sk
    from motus_train.losses import PositionLoss, gaussian_smooth_time
    t = torch.arange(300.0) / 30
    gain = lambda hz: float(gaussian_smooth_time(torch.sin(2 * math.pi * hz * t).view(1, 300, 1), 1.0)[0, 30:270].std()
                            / torch.sin(2 * math.pi * hz * t)[30:270].std())
    assert gain(1.0) > 0.95 and 0.6 < gain(4.0) < 0.8 and gain(10.0) < 0.15   # about the runtime's 4 Hz low-pass
    c = torch.full((2, 20, 4), 3.0)
    assert torch.allclose(gaussian_smooth_time(c, 1.0), c)
    mean, std = _tpose_stats()
    col = R.ROT6D_COLUMN[sk.canonical().index("LeftUpperArm")] + 1
    capture = torch.zeros(2, 24, R.REP_DIM)
    capture[:, :, col] = 2.0 * torch.sin(torch.arange(24.0) / 4)       # a slow swing
    shaky = capture.clone()
    shaky[:, :, col] += 0.3 * (-1.0) ** torch.arange(24.0)             # plus frame-to-frame shake
    w, low = torch.ones_like(capture), torch.tensor([0, 143])
    raw = PositionLoss(mean, std, 0.0, 0.0, w_speed_hist=1.0)(shaky, capture, w, capture=capture, t=low)[1]
    smoothed = PositionLoss(mean, std, 0.0, 0.0, w_speed_hist=1.0, speed_hist_sigma=1.0)(
        shaky, capture, w, capture=capture, t=low)[1]
    assert smoothed["speed_hist"] < 0.5 * raw["speed_hist"]             # the shake the filter removes is not counted


def test_speed_hist_on_the_evaluators_joints_ignores_the_fingers():
    from motus_train import representation as R, skeleton as sk
    from motus_train.fgd import EVAL_BONES
    from motus_train.losses import PositionLoss
    mean, std = _tpose_stats()
    finger = R.ROT6D_COLUMN[sk.canonical().index("LeftIndexProximal")] + 1
    capture = torch.zeros(2, 16, R.REP_DIM)
    fidget = capture.clone()
    fidget[:, :, finger] = torch.linspace(0, 4.0, 16)               # only a finger moves
    w, low = torch.ones_like(capture), torch.tensor([0, 143])
    loss = lambda joints: PositionLoss(mean, std, 0.0, 0.0, w_speed_hist=1.0, speed_hist_joints=joints)(
        fidget, capture, w, capture=capture, t=low)[1]["speed_hist"]
    assert loss(None) > 0.1
    assert loss([sk.canonical().index(n) for n in EVAL_BONES]) < 1e-6


def test_identity_speed_ceiling_lets_a_speaker_move_as_fast_as_they_ever_do_and_no_faster():
    from motus_train import representation as R, skeleton as sk
    from motus_train.losses import PositionLoss, identity_speed_ceilings
    from motus_train.windows import Clip
    mean, std = _tpose_stats()
    col = R.ROT6D_COLUMN[sk.canonical().index("LeftUpperArm")] + 1
    swing = torch.zeros(1, 12, R.REP_DIM)
    swing[0, 6:, col] = 4.0 * torch.linspace(0, 1, 6)           # a fast swing in the last six frames
    un = lambda x: (x[0] * torch.as_tensor(std) + torch.as_tensor(mean)).numpy()
    lively = Clip("a", "beat2", un(swing), np.ones(sk.N_PARTS, bool), identity=0, emotion=0)
    calm = Clip("b", "zeggs", un(0.25 * swing), np.ones(sk.N_PARTS, bool), identity=1, emotion=0)
    caps = identity_speed_ceilings([lively, calm], 3, quantile=1.0)
    hand = sk.canonical().index("LeftHand")
    assert caps.shape == (3, len(sk.canonical().parents))
    assert caps[0, hand] > 3.5 * caps[1, hand] > 0                # speeds scale with the swing
    assert torch.isinf(caps[2]).all()                            # no capture, no ceiling of its own
    rest = torch.zeros_like(swing)                               # this window's capture does not move
    w, target = torch.ones_like(swing), torch.zeros_like(swing)
    per_window = PositionLoss(mean, std, 0.0, 0.0, w_speed_cap=1.0)
    per_speaker = PositionLoss(mean, std, 0.0, 0.0, w_speed_cap=1.0, identity_cap=caps)
    excess = lambda pl, who: pl(swing, target, w, capture=rest, identity=torch.tensor([who]))[1]["speed_excess"]
    assert excess(per_window, 0) > 1e-3                          # held to the window's rest
    assert excess(per_speaker, 0) < 1e-4                         # as fast as this speaker ever moved
    assert excess(per_speaker, 1) > 1e-3                         # four times the calm speaker's fastest
    assert excess(per_speaker, 2) < 1e-4                         # the ceiling is inf, and the capture rests


def test_position_loss_skips_joints_whose_chain_is_missing():
    from motus_train import representation as R, skeleton as sk
    from motus_train.losses import PositionLoss
    mean, std = _tpose_stats()
    pl = PositionLoss(mean, std, 1.0, 1.0)
    s = sk.canonical()
    x0 = torch.zeros(1, 6, R.REP_DIM)
    w = torch.ones_like(x0)
    b, e = R.PART_COLUMNS["left_arm"]
    w[..., b:e] = 0                                       # a capture without the left arm
    pred = x0.clone()
    pred[..., R.ROT6D_COLUMN[s.index("LeftShoulder")] + 1] = 5.0  # moves the whole left arm and hand
    assert pl(pred, x0, w)[1]["pos"] == 0                 # left hand bones hang off the missing arm
    assert pl(pred, x0, torch.ones_like(x0))[1]["pos"] > 0


def test_v_init_from_x0_weights_keeps_the_x0_estimate():
    import copy
    from motus_train.train import x0_to_v_init
    torch.manual_seed(0)
    m = MMoFusion(tiny_config()).eval()
    cfg_v = copy.deepcopy(m.cfg)
    cfg_v.prediction = "v"
    mv = MMoFusion(cfg_v).eval()
    mv.load_state_dict(m.state_dict())
    x0_to_v_init(mv)
    x = torch.randn(2, 20, m.cfg.rep_dim)
    a = torch.randn(2, 20, m.cfg.audio_dim)
    e = torch.zeros(2, dtype=torch.long)
    s = Schedule.cosine(m.cfg.diffusion_steps)
    for step in (0, 500, 999):
        t = torch.full((2,), step)
        ab = float(s.alphas_cumprod[step])
        with torch.no_grad():
            want = ab ** 0.5 * x + (1 - ab) ** 0.5 * m(x, t, a, e, e)
            got = mv(x, t, a, e, e)
        assert torch.allclose(got, want, atol=1e-5)
    with torch.no_grad():   # at t = 0 the v network returns (almost) its input: the skip path
        assert (mv(x, torch.zeros(2, dtype=torch.long), a, e, e) - x).abs().max() < 0.05


def test_mirror_reflects_positions_and_swaps_sides():
    from pathlib import Path
    from motus_train import importers, representation as R, skeleton as sk
    npz = Path(__file__).resolve().parents[3] / "shared" / "data" / "paired" / "beat2" / "2_scott_0_1_1.npz"
    if not npz.exists():
        import pytest
        pytest.skip("../shared/data not present")
    rep = R.encode(importers.read_smplx_npz(npz))[:120].astype(np.float32)
    m = R.mirror(rep)
    assert np.array_equal(R.mirror(m), rep)
    s = sk.canonical()
    p = R.torch_local_positions(torch.from_numpy(rep)).numpy()
    pm = R.torch_local_positions(torch.from_numpy(m)).numpy()
    other = [s.index(n.replace("Left", "\0").replace("Right", "Left").replace("\0", "Right")) for n in s.names]
    want = p[:, other] * np.array([-1.0, 1.0, 1.0])
    assert np.abs(pm - want).max() < 1e-4              # every joint, including fingers
    assert np.abs(pm - p).max() > 0.05                 # and the motion is not symmetric already
    assert np.allclose(m[:, 0], -rep[:, 0]) and np.allclose(m[:, 1], -rep[:, 1])   # turn and sidestep
    parts = np.array([p_ in ("left_arm", "root") for p_ in sk.PARTS])
    assert list(np.asarray(sk.PARTS)[R.mirror_parts(parts)]) == ["root", "right_arm"]


def test_add_mirrored_skips_takes_that_ship_a_mirror():
    from motus_train.train import add_mirrored
    from motus_train.windows import Clip
    rep = np.zeros((10, 316), np.float32)
    mk = lambda name, audio=True: Clip(name, "s", rep, np.ones(10, bool), 0, 0,
                                       np.zeros((10, 109), np.float32) if audio else None)
    clips = [mk("2_scott_0_1_1"), mk("001_Neutral_0_x_1_0"), mk("001_Neutral_0_mirror_x_1_0"), mk("bandai_walk", False)]
    out = add_mirrored(clips)
    assert [c.name for c in out[len(clips):]] == ["2_scott_0_1_1_mirrored"]
    assert out[-1].audio is clips[0].audio


def test_speech_dropout_drops_speech_and_style_together():
    cfg = tiny_config()
    c = corpus.synthetic(frames=120)
    stats = compute_stats(c.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
    ws = WindowSampler(c.train, stats, np.asarray(cfg.column_part), speech=True, style_dropout=0.0,
                       speech_dropout=0.5, tokens_per_batch=4000, min_frames=40, max_frames=40, seed=3)
    b = ws.batch()
    dropped = b["audio_present"] == 0
    assert 0.25 < dropped.mean() < 0.75
    assert np.all(b["keep"][dropped] == 0) and np.all(b["keep"][~dropped] == 1)
    assert np.all(b["audio"][dropped] == 0)


def test_detail_path_starts_as_a_no_op_and_then_passes_input_detail():
    torch.manual_seed(0)
    m = MMoFusion(tiny_config()).eval()
    md = MMoFusion(tiny_config(detail_taps=5)).eval()
    missing, unexpected = md.load_state_dict(m.state_dict(), strict=False)
    assert not unexpected and sorted(missing) == ["detail_conv.bias", "detail_conv.weight", "detail_gain.bias",
                                                  "detail_gain.weight"]
    x = torch.randn(2, 20, m.cfg.rep_dim)
    a = torch.randn(2, 20, m.cfg.audio_dim)
    e = torch.zeros(2, dtype=torch.long)
    t = torch.full((2,), 10)
    with torch.no_grad():
        assert torch.equal(md(x, t, a, e, e), m(x, t, a, e, e))   # added to a trained model: same output
        md.detail_gain.bias.fill_(1.0)                            # full gain, identity filter: x0 = x_t
        assert torch.allclose(md(x, t, a, e, e), x, atol=1e-6)
    for bad in (4, 1, 33):
        try:
            tiny_config(detail_taps=bad)
        except ValueError:
            continue
        raise AssertionError(f"detail_taps={bad} accepted")
    try:
        tiny_config(detail_taps=5, prediction="v")
    except ValueError:
        pass
    else:
        raise AssertionError("detail path with v prediction accepted")


def test_gain_augmentation_shifts_each_window_by_one_level():
    cfg = tiny_config()
    c = corpus.synthetic(frames=120)
    stats = compute_stats(c.train, cfg.rep_dim, np.asarray(cfg.column_part), cfg.audio_dim)
    kw = dict(speech=True, style_dropout=0.0, min_frames=40, max_frames=40, masks=MaskSettings(known_p=0))
    shifts = []
    for seed in range(6):
        plain = WindowSampler(c.train, stats, np.asarray(cfg.column_part), seed=seed, **kw).batch(batch_size=1)
        loud = WindowSampler(c.train, stats, np.asarray(cfg.column_part), seed=seed, gain_db=9.0, **kw).batch(batch_size=1)
        raw = lambda b: b["audio"][0] * stats["audio_std"] + stats["audio_mean"]
        d = raw(loud) - raw(plain)
        shift = float(d[:, :64].mean())
        # one constant level per window, applied as audio_gain does it (which test_audio_gain.py
        # ties to the C++ extractor), leaving the prosody columns alone
        assert np.allclose(d[:, :64], shift, atol=1e-3)
        assert np.allclose(raw(loud), apply_gain(raw(plain), shift), atol=2e-3)
        assert np.allclose(d[:, 105:], 0, atol=1e-5)
        assert abs(shift) <= 9.0
        shifts.append(shift)
    assert np.ptp(shifts) > 3.0   # the level is drawn per window, not fixed


def test_split_tails_holds_out_the_end_of_every_paired_take():
    c = corpus.synthetic(n_clips=5, frames=200)
    c.train.append(corpus.synthetic(n_clips=1, frames=150, with_audio=False, seed=3).val[0])  # motion only
    s = corpus.split_tails(c, 0.2)
    takes = [x for x in c.train + c.val if x.audio is not None]
    tails = {x.meta["take"]: x for x in s.val if x.name.endswith("@tail")}
    heads = {x.meta["take"]: x for x in s.train if "head_frames" in x.meta}
    assert set(tails) == set(heads) == {t.name for t in takes}   # held-out takes train too now
    for t in takes:
        h, tl = heads[t.name], tails[t.name]
        assert h.frames == 160 and tl.frames == 40 and tl.meta["tail_start"] == 160
        np.testing.assert_array_equal(np.concatenate([h.rep, tl.rep]), t.rep)
        np.testing.assert_array_equal(np.concatenate([h.audio, tl.audio]), t.audio)
    assert sum(x.audio is None for x in s.train) == 1 and all(x.audio is not None for x in s.val)


def test_tempo_augmentation_stretches_speech_and_motion_together():
    cfg = tiny_config()
    frames = 400
    ramp = np.arange(frames, dtype=np.float32)[:, None]
    rep = np.zeros((frames, cfg.rep_dim), np.float32)
    rep[:, 5:6] = ramp / 100          # a position-like column: the frame index
    rep[:, 0] = 0.5                   # a rate column (yaw rate per frame)
    audio = np.zeros((frames, cfg.audio_dim), np.float32)
    audio[:, :1] = ramp / 100
    clip = corpus.Clip("ramp", "synthetic", rep, np.ones(10, bool), 0, 0, audio=audio)
    stats = {"motion_mean": np.zeros(cfg.rep_dim, np.float32), "motion_std": np.ones(cfg.rep_dim, np.float32),
             "audio_mean": np.zeros(cfg.audio_dim, np.float32), "audio_std": np.ones(cfg.audio_dim, np.float32)}
    ws = WindowSampler([clip], stats, np.asarray(cfg.column_part), speech=True, style_dropout=0.0, min_frames=60,
                       max_frames=60, masks=MaskSettings(known_p=0), tempo=0.1, seed=4)
    b = ws.batch(batch_size=24)
    speeds = []
    for x0, a in zip(b["x0"], b["audio"]):
        m_slope = np.polyfit(np.arange(60), x0[:, 5] * 100, 1)[0]
        a_slope = np.polyfit(np.arange(60), a[:, 0] * 100, 1)[0]
        assert abs(m_slope - a_slope) < 1e-3              # the speech keeps pace with the motion
        assert 0.9 - 1e-3 < m_slope < 1.1 + 1e-3            # within the +-10 % stretch
        assert np.allclose(x0[:, 0], 0.5 * m_slope, atol=1e-3)   # rates scale with the tempo
        speeds.append(m_slope)
    assert np.ptp(speeds) > 0.08                            # a tempo drawn per window
    plain = WindowSampler([clip], stats, np.asarray(cfg.column_part), speech=True, style_dropout=0.0, min_frames=60,
                          max_frames=60, masks=MaskSettings(known_p=0), seed=4).batch(batch_size=4)
    assert np.allclose(np.diff(plain["x0"][:, :, 5] * 100, axis=1), 1.0, atol=1e-4)


def test_training_starts_from_an_exported_model(tmp_path, synthetic_data):
    # A new machine has only the repo: the shipped .safetensors must be enough to go on training
    # (weights, config and statistics; a fresh optimiser), with the in-take split and tempo.
    from motus_train import export, train
    data = synthetic_data
    first = tmp_path / "a.pt"
    common = ["--size", "tiny", "--data", str(data), "--tokens", "240", "--max-frames", "60", "--warmup", "2",
              "--eval-every", "5", "--device", "cpu", "--val-tail", "0.2", "--tempo-aug", "0.1"]
    assert train.main(["--phase", "finetune", "--out", str(first), "--steps", "3", "--log-file",
                       str(tmp_path / "a.jsonl"), *common]) == 0
    # validated on the held-out tails (60 frames of each take)
    assert json.loads((tmp_path / "a.jsonl").read_text().splitlines()[-1])["final_val"]["loss"] > 0
    exported = tmp_path / "a.safetensors"
    assert export.main(["--checkpoint", str(first), "--out", str(exported)]) == 0
    second = tmp_path / "b.pt"
    assert train.main(["--phase", "finetune", "--init", str(exported), "--out", str(second), "--steps", "2",
                       "--keep-stats", "--log-file", str(tmp_path / "b.jsonl"), *common]) == 0
    a, b = torch.load(first, weights_only=False), torch.load(second, weights_only=False)
    same = lambda cfg: {k: v for k, v in cfg.items() if not k.endswith("_version")}   # the exporter stamps these
    assert b["step"] == 2 and same(b["config"]) == same(a["config"]) and b["info"]["val_tail"] == 0.2
    np.testing.assert_array_equal(b["stats"]["motion_mean"], a["stats"]["motion_mean"])
    moved = [k for k in a["ema"] if not torch.equal(a["ema"][k], b["ema"][k])]
    assert moved   # trained on from the exported weights ...
    model, _, _ = export.load(exported)
    start = {k: v for k, v in model.state_dict().items()}
    assert all(torch.allclose(start[k], b["model"][k], atol=0.05) for k in start)   # ... not from scratch


def test_distill_target_is_the_guided_x0_of_two_explicit_passes():
    # The student learns what the runtime's sampler computes at ω: ∅ + ω (cond − ∅), the ∅ pass
    # with the style dropped (and, for uncond "speech", the speech), each window's cond pass with
    # its own flags; a window whose own conditioning drops speech and style gets the teacher's
    # plain output (so the student's ∅ pass stays the teacher's).
    from motus_train.train import Distill
    cfg, b = tiny_speech_batch(40, 4, known_p=0.5, part_mask_p=0.5)
    b["keep"], b["audio_present"] = torch.tensor([1.0, 1.0, 0.0, 1.0]), torch.tensor([1.0, 0.0, 1.0, 1.0])
    teacher = MMoFusion(cfg).eval()
    x_t, t = torch.randn(b["x0"].shape), torch.tensor([900, 500, 100, 10])
    run = lambda keep, present: teacher(x_t, t, b["audio"], b["emotion"], b["identity"], keep, b["x0"],
                                        b["known_mask"], b["visible"], present)
    with torch.no_grad():
        cond = run(b["keep"], b["audio_present"])
        for uncond, present in (("style", b["audio_present"]), ("speech", torch.zeros(4))):
            empty = run(torch.zeros(4), present)
            got = Distill(teacher, 3.5, uncond).target(x_t, t, b)
            torch.testing.assert_close(got, empty + 3.5 * (cond - empty), rtol=1e-4, atol=1e-5)
            assert (got - cond).abs().max() > 1e-3   # guidance changed it
        dropped = dict(b, keep=torch.zeros(4), audio_present=torch.zeros(4))
        plain = teacher(x_t, t, b["audio"], b["emotion"], b["identity"], torch.zeros(4), b["x0"], b["known_mask"],
                        b["visible"], torch.zeros(4))
        torch.testing.assert_close(Distill(teacher, 3.5, "speech").target(x_t, t, dropped), plain)


def tiny_teacher(tmp_path, data, guidance: str):
    """(a tiny model briefly fine-tuned and exported at `guidance` with uncond speech, the train
    flags it used): the teacher of the distillation tests."""
    from motus_train import export, train
    common = ["--size", "tiny", "--data", str(data), "--tokens", "240", "--max-frames", "60", "--warmup", "2",
              "--device", "cpu", "--lr", "3e-3", "--ema", "0.5"]
    first = tmp_path / "teacher.pt"
    assert train.main(["--phase", "finetune", "--out", str(first), "--steps", "4", "--eval-every", "100",
                       *common]) == 0
    # without --log-file the log goes beside the checkpoint, not into a folder shared by every run
    assert [json.loads(ln)["step"] for ln in (tmp_path / "teacher.jsonl").read_text().splitlines()
            if '"loss"' in ln][-1] == 4
    teacher = tmp_path / "teacher.safetensors"
    assert export.main(["--checkpoint", str(first), "--out", str(teacher), "--guidance", guidance,
                        "--uncond", "speech"]) == 0
    return teacher, common


def test_guidance_distillation_moves_the_student_toward_the_guided_teacher(tmp_path, synthetic_data):
    from motus_train import export, train
    data = synthetic_data
    teacher, common = tiny_teacher(tmp_path, data, "4")
    student = tmp_path / "student.pt"
    log = tmp_path / "s.jsonl"
    assert train.main(["--phase", "finetune", "--init", str(teacher), "--distill", str(teacher), "--out",
                       str(student), "--steps", "24", "--eval-every", "4", "--log-file", str(log), *common]) == 0
    recs = [json.loads(line) for line in log.read_text().splitlines()]
    vals = [r["val"]["loss"] for r in recs if "val" in r]
    assert vals[-1] < 0.7 * vals[0], vals   # the held-out gap to the guided teacher closes
    ck = torch.load(student, weights_only=False)
    assert ck["config"]["guidance"] == 1.0 and ck["config"]["uncond"] == "speech"
    assert ck["info"]["distill"] == {"teacher": str(teacher), "guidance": 4.0, "uncond": "speech"}
    t_model, t_stats, _ = export.load(teacher)
    np.testing.assert_array_equal(ck["stats"]["motion_mean"], t_stats["motion_mean"])   # the teacher's units
    # --resume keeps distilling without being told again
    assert train.main(["--resume", str(student), "--data", str(data), "--device", "cpu", "--steps", "2",
                       "--eval-every", "100", "--log-file", str(log)]) == 0
    assert torch.load(student, weights_only=False)["info"]["distill"]["guidance"] == 4.0
    with pytest.raises(SystemExit):   # ω 1 has nothing to distil: refused, not silently run
        train.main(["--phase", "finetune", "--init", str(teacher), "--distill", str(teacher),
                    "--distill-guidance", "1", "--out", str(tmp_path / "x.pt"), "--steps", "1", *common])


def test_step_distilled_sampler_at_n_steps_retraces_the_teachers_k_steps_per_student_step():
    # A student that predicted the StepDistill target exactly, sampled by the runtime's Python twin
    # (diffusion.sample, respaced DDIM), must land where the teacher's chain of k DDIM steps per
    # student step lands (k = 2: τ → the midpoint → the next grid step), for several grid sizes.
    import math
    from motus_train.diffusion import respaced_timesteps, sample
    from motus_train.train import StepDistill
    cfg, b = tiny_speech_batch(40, 3, known_p=0.0, part_mask_p=0.5)
    teacher = MMoFusion(cfg).eval()
    sched = Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s)
    ac = sched.alphas_cumprod
    run = lambda x, t: teacher(x, t if torch.is_tensor(t) else torch.full((3,), t), b["audio"], b["emotion"], b["identity"], b["keep"], b["x0"],
                               b["known_mask"], b["visible"], b["audio_present"])
    x_T = torch.randn(b["x0"].shape, generator=torch.Generator().manual_seed(3))
    for n, k in ((1, 2), (2, 2), (4, 2), (3, 5)):
        sd = StepDistill(teacher, 1.0, "speech", steps=n, substeps=k, alphas_cumprod=ac,
                         col_part=np.asarray(cfg.column_part))
        with torch.no_grad():
            student = sample(lambda x, t: sd.target(x, t, b), x_T.shape, sched, "ddim", n, x_T=x_T)
            x, ts = x_T.clone(), respaced_timesteps(cfg.diffusion_steps, n)[::-1]
            for i, t in enumerate(ts):
                nxt = ts[i + 1] if i + 1 < len(ts) else -1
                points = [t] + [((k - j) * t + j * max(nxt, 0)) // k for j in range(1, k)] + [nxt]
                for a, c in zip(points, points[1:]):
                    ab, ab_c = ac[a], (ac[c] if c >= 0 else 1.0)
                    x0 = run(x, a)
                    x = math.sqrt(ab_c) * x0 + math.sqrt(1 - ab_c) * (x - math.sqrt(ab) * x0) / math.sqrt(1 - ab)
        torch.testing.assert_close(student, x, rtol=1e-3, atol=1e-3)
        with torch.no_grad():   # and it is not what one teacher step per grid step gives
            one = sample(run, x_T.shape, sched, "ddim", n, x_T=x_T)
        assert (one - x).abs().max() > 1e-2, (n, k)


def test_step_distillation_moves_a_one_step_student_toward_the_teachers_two_steps(tmp_path, synthetic_data):
    from motus_train import export, train
    data = synthetic_data
    teacher, common = tiny_teacher(tmp_path, data, "1")
    student, log = tmp_path / "student.pt", tmp_path / "s.jsonl"
    assert train.main(["--phase", "finetune", "--init", str(teacher), "--distill", str(teacher), "--step-distill",
                       "1", "--out", str(student), "--steps", "24", "--eval-every", "4", "--log-file", str(log),
                       *common]) == 0
    vals = [json.loads(line)["val"]["loss"] for line in log.read_text().splitlines() if '"val"' in line]
    assert vals[-1] < 0.7 * vals[0], vals   # the gap to the teacher's two steps closes
    ck = torch.load(student, weights_only=False)
    assert ck["config"]["offline_steps"] == ck["config"]["live_steps"] == 1   # the grid it was trained on
    assert ck["info"]["distill"] == {"teacher": str(teacher), "guidance": 1.0, "uncond": "speech", "steps": 1,
                                     "substeps": 2}
    out = tmp_path / "student.safetensors"   # the exported file carries its step counts to the runtime
    assert export.main(["--checkpoint", str(student), "--out", str(out)]) == 0
    model, _, _ = export.load(out)
    assert (model.cfg.offline_steps, model.cfg.live_steps) == (1, 1)
    assert train.main(["--resume", str(student), "--data", str(data), "--device", "cpu", "--steps", "2",
                       "--eval-every", "100", "--log-file", str(log)]) == 0
    assert torch.load(student, weights_only=False)["info"]["distill"]["steps"] == 1   # kept on --resume
    for bad in (["--step-distill", "2"], ["--distill", str(teacher), "--step-distill", "0"],
                ["--distill", str(teacher), "--step-distill", "2", "--step-distill-substeps", "1"]):
        with pytest.raises(SystemExit):   # no teacher, or no steps: refused, not silently run
            train.main(["--phase", "finetune", "--init", str(teacher), *bad, "--out", str(tmp_path / "x.pt"),
                        "--steps", "1", *common])
