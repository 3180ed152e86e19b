"""`motus complete` (issue 18): the C++ completion window against the Python sampler, and the CLI
on real capture: kept frames and parts unchanged, seams as smooth as the clip (a hard cut is
not), prediction, missing parts, and every error path with a one-line message."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "training"))

from motus_train import diffusion  # noqa: E402
from motus_train import representation as R  # noqa: E402
from motus_train import skeleton as sk  # noqa: E402
from motus_train.bvh import read_bvh, write_bvh  # noqa: E402
from motus_train.export import load  # noqa: E402
from motus_train.importers import resample  # noqa: E402
from motus_train.native import load_native  # noqa: E402

BUILD = Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
SHIPPED = ROOT / "assets" / "models" / "default.safetensors"
CMU = ROOT.parent / "shared" / "data" / "motion" / "cmu" / "131_01.bvh"
BEAT2 = ROOT.parent / "shared" / "data" / "paired" / "beat2" / "2_scott_0_2_2.npz"
BEAT2_WAV = BEAT2.with_suffix(".wav")

needs_data = pytest.mark.skipif(not CMU.exists() or not BEAT2.exists(), reason="../shared/data not present")


def _motus(*args, check=True):
    r = subprocess.run([str(MOTUS), *map(str, args)], capture_output=True, text=True, timeout=300)
    if check:
        assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def beat2_30(tmp_path_factory) -> Path:
    """12 s of the held-out BEAT2 take as a 30 fps canonical BVH (what users hand to complete)."""
    from motus_train.importers import read_smplx_npz
    c = read_smplx_npz(BEAT2)
    c = R.Clip(30.0, np.asarray(c.root)[:360], np.asarray(c.quats)[:360], c.parts, {})
    p = tmp_path_factory.mktemp("complete") / "beat2.bvh"
    write_bvh(c, p)
    return p


def _positions(c):
    return R.forward_kinematics(np.asarray(c.root), np.asarray(c.quats))[0]


def _steps(pos):
    """Mean joint displacement from frame f-1 to f (index f), metres."""
    s = np.zeros(len(pos))
    s[1:] = np.linalg.norm(np.diff(pos, axis=0), axis=-1).mean(1)
    return s


def _angle_deg(q1, q2):
    d = np.abs(np.sum(np.asarray(q1) * np.asarray(q2), -1)).clip(0, 1)
    return np.degrees(2 * np.arccos(d))


# ---- the completion window: C++ against the Python sampler -------------------------------------

@pytest.mark.skipif(not SHIPPED.exists(), reason="no shipped model")
@pytest.mark.parametrize("speech,guidance", [(True, 2.5), (False, 1.0)])
def test_part_and_frame_masked_window_matches_python_sampler(speech, guidance):
    eng_mod = load_native("engine")
    model, stats, _ = load(SHIPPED)
    cfg = model.cfg
    T, D, P = 40, cfg.rep_dim, cfg.n_parts
    rng = np.random.default_rng(4)
    if CMU.exists():
        rep = R.encode(resample(read_bvh(CMU), 30.0))[:T].astype(np.float32)
    else:
        rep = rng.normal(0, 1, (T, D)).astype(np.float32) * stats["motion_std"] + stats["motion_mean"]
    parts = np.zeros((1, T, P), np.uint8)
    parts[0, :10] = 1                                   # continuation: the first 10 frames known
    keep_parts = [sk.PART_INDEX[p] for p in ("root", "head", "spine", "left_leg", "right_leg")]
    parts[0, 10:30, keep_parts] = 1                     # then only the body; arms and hands generated
    feats = rng.normal(0, 1, (1, T, cfg.audio_dim)).astype(np.float32)
    seed, steps = 9, 6
    x_T = np.asarray(eng_mod.gaussian_noise(seed, 0, T * D), np.float32).reshape(1, T, D)
    eng = eng_mod.Engine(str(SHIPPED), 2)
    out = eng.generate(feats, np.array([1], np.int32), np.array([0], np.int32), np.array([seed], np.uint64), "ddim",
                       steps, guidance, initial_noise=x_T, known=rep[None], known_parts=parts, speech=speech)

    mean, std = stats["motion_mean"], stats["motion_std"]
    known = torch.from_numpy((rep[None] - mean) / std).float()
    kparts = torch.from_numpy(parts.astype(np.float32))
    cols = kparts[..., torch.tensor(cfg.column_part)]
    known = known * cols
    audio = torch.from_numpy((feats - stats["audio_mean"]) / stats["audio_std"]).float()
    den = diffusion.guided(model, audio, torch.tensor([1]), torch.tensor([0]), guidance, known=known, known_mask=kparts,
                           uncond=cfg.uncond, speech=speech)
    sched = diffusion.Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s)
    noise = lambda i: torch.from_numpy(np.asarray(eng_mod.gaussian_noise(seed, 2 + 2 * i, T * D), np.float32)
                                       .reshape(1, T, D))
    ref = diffusion.sample(den, (1, T, D), sched, "ddim", steps, known=known, known_cols=cols,
                           x_T=torch.from_numpy(x_T), clamp_noise=noise).numpy() * std + mean
    gen = cols.numpy() == 0
    assert gen.sum() > 0.3 * gen.size
    assert np.abs(out[gen] - ref[gen]).max() <= 1e-3, np.abs(out[gen] - ref[gen]).max()
    assert np.array_equal(out[~gen], rep[None][~gen])   # known entries returned exactly


# ---- the CLI on real capture -------------------------------------------------------------------

@needs_data
def test_fill_keeps_the_rest_and_joins_smoothly(beat2_30, tmp_path):
    out = tmp_path / "out.bvh"
    r = _motus("complete", beat2_30, out, "--fill", "4-5", "--fill", "240f-270f")
    assert "60 generated" in r.stderr, r.stderr
    a, b = read_bvh(beat2_30), read_bvh(out)
    assert len(b.root) == len(a.root)
    keep = np.ones(len(a.root), bool)
    keep[120:150] = keep[240:270] = False
    # Kept frames: unchanged within BVH text rounding (write -> read moves rotations <= 0.04 deg).
    assert _angle_deg(a.quats[keep], b.quats[keep]).max() < 0.1
    assert np.abs(a.root[keep] - b.root[keep]).max() < 1e-4
    assert _angle_deg(a.quats[~keep], b.quats[~keep]).max() > 5   # the spans really are new motion
    # Seams: the step into and out of each span is within the clip's own 99th percentile step
    # (x1.5); a hard cut to frames 3 s away is not (the negative control).
    sa, sb = _steps(_positions(a)), _steps(_positions(b))
    bound = 1.5 * np.percentile(sa[1:], 99)
    for f in (120, 150, 240, 270):
        assert sb[f] <= bound, (f, sb[f], bound)
    cut = R.Clip(30.0, np.array(a.root), np.array(a.quats), a.parts, {})
    cut.root[120:150], cut.quats[120:150] = a.root[210:240], a.quats[210:240]
    sc = _steps(_positions(cut))
    assert max(sc[120], sc[150]) > bound


@needs_data
def test_parts_regenerate_only_those_bones_under_speech(beat2_30, tmp_path):
    out = tmp_path / "arms.bvh"
    _motus("complete", beat2_30, out, "--parts", "left_arm,right_arm", "--audio", BEAT2_WAV, "--steps", "8")
    a, b = read_bvh(beat2_30), read_bvh(out)
    s = sk.canonical()
    arm = [j for p in ("left_arm", "right_arm") for j in s.bones_of(p)]
    other = [j for j in range(s.size) if j not in arm]
    assert _angle_deg(a.quats[:, other], b.quats[:, other]).max() < 0.1
    assert np.abs(a.root - b.root).max() < 1e-4
    assert np.median(_angle_deg(a.quats[:, arm], b.quats[:, arm])) > 1.0


@needs_data
def test_extend_predicts_past_the_end(beat2_30, tmp_path):
    out = tmp_path / "ext.bvh"
    _motus("complete", beat2_30, out, "--extend", "1.5")
    a, b = read_bvh(beat2_30), read_bvh(out)
    T = len(a.root)
    assert len(b.root) == T + 45
    assert _angle_deg(a.quats, b.quats[:T]).max() < 0.1
    sa, sb = _steps(_positions(a)), _steps(_positions(b))
    assert sb[T] <= 1.5 * np.percentile(sa[1:], 99)
    assert np.isfinite(b.quats).all() and np.abs(b.root[T:] - b.root[T - 1]).max() < 1.0   # no flying off


@needs_data
def test_missing_parts_auto_completes_the_hands_cmu_lacks(tmp_path):
    out = tmp_path / "hands.bvh"
    r = _motus("complete", CMU, out, "--missing-parts", "auto", "--steps", "8")
    assert "left_hand,right_hand" in r.stderr and "resampled to 30" in r.stderr, r.stderr
    b = read_bvh(out)
    s = sk.canonical()
    fingers = s.bones_of("left_hand") + s.bones_of("right_hand")
    assert _angle_deg(b.quats[:, fingers], np.array([0, 0, 0, 1.0])).mean() > 2   # no longer at rest


@needs_data
@pytest.mark.parametrize("args,code,words", [
    (["--fill", "11-13"], 1, "outside the clip"),
    (["--fill", "2-2.01"], 1, "shorter than one frame"),
    (["--fill", "2to3"], 1, "is not FROM-TO"),
    (["--fill", "3-2"], 1, "shorter than one frame"),
    (["--parts", "tail"], 1, "no body part 'tail'"),
    (["--parts", "face"], 1, "no motion channels"),
    ([], 2, "nothing to do"),
    (["--missing-parts", "all"], 2, "not a mode"),
    (["--extend", "-1"], 1, "--extend"),
    (["--fill", "1-2", "--emotion", "furious"], 1, "furious"),
])
def test_bad_requests_get_one_line_errors(beat2_30, tmp_path, args, code, words):
    r = _motus("complete", beat2_30, tmp_path / "o.bvh", *args, check=False)
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and words in lines[0], r.stderr
    assert not (tmp_path / "o.bvh").exists()


@needs_data
def test_bad_files_are_named(beat2_30, tmp_path):
    missing = _motus("complete", tmp_path / "nope.bvh", tmp_path / "o.bvh", "--extend", "1", check=False)
    assert missing.returncode == 1 and "nope.bvh" in missing.stderr and "no such file" in missing.stderr
    junk = tmp_path / "junk.bvh"
    junk.write_text("HIERARCHY\nROOT Hips\n{\n")
    bad = _motus("complete", junk, tmp_path / "o.bvh", "--extend", "1", check=False)
    assert bad.returncode == 1 and "junk.bvh" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    wrong = _motus("complete", beat2_30, tmp_path / "o.mp4", "--extend", "1", check=False)
    assert wrong.returncode == 1 and ".bvh" in wrong.stderr
    no_audio = _motus("complete", beat2_30, tmp_path / "o.bvh", "--extend", "1", "--audio", tmp_path / "x.wav", check=False)
    assert no_audio.returncode == 1 and "x.wav" in no_audio.stderr
