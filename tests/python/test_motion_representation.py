"""Representation: Python round trip, and C++ (motus_motion_native) and Python agree."""
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "training"))
from motus_train import representation as rep  # noqa: E402
from motus_train import skeleton as sk  # noqa: E402
from motus_train.bvh import native  # noqa: E402


def smooth_clip(T=240, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(T) / 30.0
    root = np.stack([0.5 * np.sin(t), 0.95 + 0.02 * np.sin(3 * t), 0.8 * t], -1)
    rv = np.cumsum(rng.normal(scale=0.05, size=(T, sk.N_BONES, 3)), 0)
    rv[:, 0] = np.stack([0.1 * np.sin(2 * t), 0.7 * t, 0.05 * np.cos(t)], -1)
    q = Rotation.from_rotvec(rv.reshape(-1, 3)).as_quat().reshape(T, sk.N_BONES, 4)
    return rep.Clip(30.0, root, q)


def quat_angle_deg(a, b):
    d = (Rotation.from_quat(a.reshape(-1, 4)).inv() * Rotation.from_quat(b.reshape(-1, 4))).magnitude()
    return np.degrees(d).max()


def test_layout_matches_cpp():
    m = native()
    assert m.REP_DIM == rep.REP_DIM == 316
    assert tuple(m.bone_names()) == sk.canonical().names
    assert {k: tuple(v) for k, v in m.part_columns().items()} == rep.PART_COLUMNS


def test_python_round_trip_lossless():
    c = smooth_clip()
    r = rep.encode(c)
    d = rep.decode(r, c.fps, rep.root_start(c))
    assert np.abs(d.root - c.root).max() <= 1e-5
    assert quat_angle_deg(d.quats, c.quats) <= 1e-5
    assert np.abs(rep.encode(d) - r).max() <= 1e-5


def test_cpp_and_python_agree_on_encode_and_decode():
    m = native()
    c = smooth_clip()
    # MotionClip stores float32; give both sides the same float32 values.
    c.root = c.root.astype(np.float32).astype(np.float64)
    c.quats = c.quats.astype(np.float32).astype(np.float64)
    py_rep = rep.encode(c)
    cpp_rep = m.encode(c.root, c.quats, c.fps)
    assert cpp_rep.shape == py_rep.shape
    assert np.abs(cpp_rep - py_rep).max() <= 1e-5
    start = rep.root_start(c)
    cd = m.decode(cpp_rep, c.fps, start)
    pd = rep.decode(cpp_rep.astype(np.float64), c.fps, start)
    assert np.abs(cd["root"] - pd.root).max() <= 1e-4
    assert quat_angle_deg(cd["quats"], pd.quats) <= 1e-3


def test_torch_fk_matches_numpy_fk():
    torch = pytest.importorskip("torch")
    c = smooth_clip(T=20)
    r = rep.encode(c)
    P, _ = rep.forward_kinematics(c.root, c.quats)
    # torch positions are in the heading frame with the Hips at (0, height, 0)
    yaw = rep.heading_yaw(c.quats[:, 0])
    local = P - c.root[:, None] * np.array([1, 0, 1])
    local = np.einsum("tij,tkj->tki", Rotation.from_rotvec(np.stack([0 * yaw, -yaw, 0 * yaw], -1)).as_matrix(), local)
    tp = rep.torch_local_positions(torch.tensor(r)).numpy()
    assert np.abs(tp - local).max() <= 1e-6


def test_stats_skip_missing_parts():
    c = smooth_clip(T=50)
    r = rep.encode(c)
    parts = np.ones(sk.N_PARTS, dtype=bool)
    parts[sk.PART_INDEX["left_hand"]] = False
    s = rep.compute_stats([r], [parts])
    b, e = rep.PART_COLUMNS["left_hand"]
    assert np.all(s.mean[b:e] == 0) and np.all(s.std[b:e] == 1)
    b, e = rep.PART_COLUMNS["right_hand"]
    assert np.allclose(s.mean[b:e], r[:, b:e].mean(0), atol=1e-6)
    assert np.allclose(s.denormalize(s.normalize(r)), r, atol=1e-5)


def _scipy_lowpass(c, cutoff_hz):
    """An independent implementation of the runtime's output low-pass: scipy's Butterworth on each
    channel (quaternions kept on one hemisphere, renormalised), started at rest on the first frame."""
    from scipy.signal import butter, lfilter
    b, a = butter(2, cutoff_hz / (c.fps / 2))
    f = lambda x: lfilter(b, a, x - x[:1], axis=0) + x[:1]
    q = c.quats.copy()
    for t in range(1, len(q)):
        q[t] *= np.where((q[t] * q[t - 1]).sum(-1, keepdims=True) < 0, -1.0, 1.0)
    q = f(q)
    return f(c.root), q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_output_lowpass_matches_scipy_butterworth():
    # The Pipeline's PoseSmoother through the binding (what motus_train.eval scores) against scipy,
    # on motion with frame-to-frame shake added to every bone.
    c = smooth_clip(T=300)
    rng = np.random.default_rng(1)
    shake = Rotation.from_rotvec(rng.normal(scale=0.03, size=(300 * sk.N_BONES, 3)))
    c.quats = (Rotation.from_quat(c.quats.reshape(-1, 4)) * shake).as_quat().reshape(c.quats.shape)
    r = rep.encode(c)
    out = native().smooth_rep(r.astype(np.float32), 4.0, 30.0, aligned=False)   # live: causal
    d = rep.decode(out, 30.0)
    root0 = rep.decode(r, 30.0).root
    c0 = rep.Clip(30.0, root0, rep.decode(r, 30.0).quats)
    want_root, want_q = _scipy_lowpass(c0, 4.0)
    assert np.abs(d.root - want_root).max() < 1e-4
    assert quat_angle_deg(d.quats, want_q) < 0.01
    # and it did filter: the shake's frame-to-frame rotation is mostly gone
    step = lambda q: quat_angle_deg(q[1:], q[:-1])
    assert step(d.quats) < 0.5 * step(c0.quats)
    # offline (the default): the same filter with its ~1.7-frame lag taken out, 2 frames earlier,
    # the last pose held for the look-ahead at the end
    a = rep.decode(native().smooth_rep(r.astype(np.float32), 4.0, 30.0), 30.0)
    assert quat_angle_deg(a.quats[:-2], want_q[2:]) < 0.01
    held = rep.Clip(30.0, np.concatenate([root0, root0[-1:].repeat(2, 0)]),
                    np.concatenate([c0.quats, c0.quats[-1:].repeat(2, 0)]))
    assert quat_angle_deg(a.quats[-2:], _scipy_lowpass(held, 4.0)[1][-2:]) < 0.01
    # 0 Hz is off: the representation comes back as it went in (but for frame 0's root velocity,
    # which decoding does not use)
    off = native().smooth_rep(r.astype(np.float32), 0.0, 30.0)
    np.testing.assert_allclose(off[1:], r[1:], atol=1e-4)  # float32 root rates
    np.testing.assert_allclose(off[0, 3:], r[0, 3:], atol=1e-5)
    with pytest.raises(ValueError, match="cutoff"):
        native().smooth_rep(r.astype(np.float32), 15.0, 30.0)
