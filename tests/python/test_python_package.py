"""The `motus` Python package from the source tree: render, Motion and its writers, streams,
completion, errors, and threads sharing one Model. Parity is against the CLI run live beside it."""
import subprocess
import threading

import numpy as np
import pytest
import soundfile as sf

from motus_pkg import MOTUS, ROOT, SPEECH, motus


@pytest.fixture(scope="module")
def model():
    return motus.Model()


def cli_bvh(tmp_path, *options):
    out = tmp_path / "cli.bvh"
    r = subprocess.run([str(MOTUS), "render", "--audio", str(SPEECH), "--out-bvh", str(out), *options],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out.read_bytes()


def test_render_bvh_is_the_clis_byte_for_byte(model, tmp_path):
    x = model.render(SPEECH, seed=3, emotion="happy", steps=4)
    x.to_bvh(tmp_path / "py.bvh")
    assert (tmp_path / "py.bvh").read_bytes() == cli_bvh(tmp_path, "--seed", "3", "--emotion", "happy", "--steps", "4")
    y = model.render(SPEECH)  # defaults: the model's, as the CLI's
    y.to_bvh(tmp_path / "py2.bvh")
    assert (tmp_path / "py2.bvh").read_bytes() == cli_bvh(tmp_path)


def test_motion_shapes_and_defaults(model):
    x = model.render(str(SPEECH))
    T = 540
    assert x.rotations.shape == (T, len(x.bones), 4) and x.rotations.dtype == np.float32
    assert x.root_position.shape == (T, 3) and x.face.shape == (T, len(x.face_names))
    assert x.bones[0] == "Hips" and x.parents[0] == -1 and x.fps == 30
    np.testing.assert_allclose(np.linalg.norm(x.rotations, axis=-1), 1.0, atol=1e-3)
    assert x.face[:, :5].max() > 0.3  # the mouth talks
    d = model.defaults
    assert {"offline_steps", "live_steps", "offline_guidance", "live_guidance", "smooth_hz", "live_smooth_hz",
            "fps"} <= set(d)
    assert "neutral" in model.emotions and model.identities


def test_array_input_matches_the_file_and_other_rates_resample(model):
    pcm, rate = sf.read(str(SPEECH), dtype="float32")
    a = model.render(SPEECH, seed=1)
    b = model.render(pcm, rate, seed=1)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    c = model.render(pcm[::2].copy(), rate // 2, seed=1)  # 8 kHz speech, same length of time
    assert abs(c.frames - a.frames) <= 1
    other = model.render(SPEECH, seed=2)
    assert np.abs(other.rotations - a.rotations).max() > 1e-3  # the seed matters


def test_bad_input_raises_the_runtimes_one_line_errors(model, tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.wav"):
        model.render(tmp_path / "nope.wav")
    junk = tmp_path / "junk.wav"
    junk.write_bytes(np.random.default_rng(0).bytes(4000))
    with pytest.raises(ValueError, match="junk.wav"):
        model.render(junk)
    pcm = np.zeros(16000, np.float32)
    with pytest.raises(ValueError, match="sample_rate"):
        model.render(pcm)
    with pytest.raises(ValueError, match="emotion"):
        model.render(pcm, 16000, emotion="furious")
    with pytest.raises(ValueError, match="steps"):
        model.render(pcm, 16000, steps=0)
    with pytest.raises(ValueError, match="guidance"):
        model.render(pcm, 16000, guidance=99)
    bad = pcm.copy()
    bad[5] = np.nan
    with pytest.raises(ValueError, match="sample 5"):
        model.render(bad, 16000)
    with pytest.raises(FileNotFoundError, match="none.safetensors"):
        motus.Model(tmp_path / "none.safetensors")
    with pytest.raises(ValueError) as e:
        motus.Model(junk)  # not a model file: one line naming it
    assert "junk.wav" in str(e.value) and "\n" not in str(e.value)


def test_motion_files_round_trip(model, tmp_path):
    x = model.render(SPEECH, steps=2)
    x.to_npz(tmp_path / "m.npz")
    z = np.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(z["rotations"], x.rotations)
    np.testing.assert_array_equal(z["root_position"], x.root_position)
    np.testing.assert_array_equal(z["face"], x.face)
    assert list(z["bones"]) == x.bones and list(z["face_names"]) == x.face_names and float(z["fps"]) == 30
    x.to_bvh(tmp_path / "m.bvh")
    back = motus.Motion.from_file(tmp_path / "m.bvh")
    assert back.frames == x.frames and back.fps == 30
    # BVH keeps Euler angles to 4 decimals: the same rotations up to the sign of the quaternion.
    dots = np.abs(np.sum(back.rotations * x.rotations, axis=-1))
    assert dots.min() > 0.9999
    np.testing.assert_allclose(back.root_position, x.root_position, atol=1e-4)


def test_to_video_writes_an_mp4_with_every_frame(model, tmp_path):
    x = model.render(np.asarray(sf.read(str(SPEECH), dtype="float32")[0][:16000]), 16000, steps=2)
    out = tmp_path / "v.mp4"
    x.to_video(out, size=(320, 240), audio=SPEECH)
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                            "stream=nb_read_frames,width,height", "-of", "csv=p=0", str(out)],
                           capture_output=True, text=True, check=True).stdout.strip()
    w, h, n = (int(v) for v in probe.split(","))
    assert (w, h, n) == (320, 240, x.frames)
    with pytest.raises(FileNotFoundError):
        x.to_video(tmp_path / "v2.mp4", avatar=tmp_path / "none.vrm")


def test_offline_stream_gives_the_render_motion(model):
    pcm, rate = sf.read(str(SPEECH), dtype="float32")
    x = model.render(pcm, rate, seed=4)
    poses = []
    with model.stream("offline", seed=4) as s:
        for at in range(0, len(pcm), 7000):
            assert s.feed(pcm[at:at + 7000], rate)
            while (p := s.poll()) is not None:
                poses.append(p)
        s.finish()
        while (p := s.poll()) is not None:
            poses.append(p)
        st = s.stats()
    assert len(poses) == x.frames and st["poses_out"] == x.frames
    assert st["sampler_steps"] == model.defaults["offline_steps"]
    rot = np.stack([p.rotations for p in poses])
    dots = np.abs(np.sum(rot * x.rotations, axis=-1))  # the C API hands out normalised quaternions
    assert dots.min() > 1 - 1e-5
    assert np.all(np.diff([p.time for p in poses]) > 0)
    with pytest.raises(ValueError):
        s.poll()  # closed


def test_live_stream_hands_out_poses_as_audio_arrives(model):
    pcm, rate = sf.read(str(SPEECH), dtype="float32")
    import time
    with model.stream("live") as s:
        got = []
        chunk = rate // 20
        t0 = time.monotonic()
        for k, at in enumerate(range(0, 3 * rate, chunk)):
            s.feed(pcm[at:at + chunk], rate)
            while (p := s.poll()) is not None:
                got.append(p)
            time.sleep(max(0.0, t0 + (k + 1) * 0.05 - time.monotonic()))  # real time
        with pytest.raises(ValueError, match="guidance"):
            s.set_guidance(-1)
        s.finish()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and (not got or got[-1].time < 2.5):
            if (p := s.poll()) is not None:
                got.append(p)
            else:
                time.sleep(0.01)
        st = s.stats()
    assert len(got) > 30 and st["poses_out"] == len(got)
    assert np.all(np.diff([p.time for p in got]) > 0)
    assert got[0].rotations.shape == (52, 4) and got[0].expressions.shape == (len(motus.face_names()),)


def test_threads_share_one_model_and_get_what_each_gets_alone(model):
    pcm, rate = sf.read(str(SPEECH), dtype="float32")
    alone = [model.render(pcm, rate, seed=s, threads=1).rotations for s in range(4)]
    together = [None] * 4

    def run(s):
        together[s] = model.render(pcm, rate, seed=s, threads=1).rotations

    ts = [threading.Thread(target=run, args=(s,)) for s in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for a, b in zip(alone, together):
        np.testing.assert_array_equal(a, b)


def test_complete_keeps_the_clip_and_extends_it(model, tmp_path):
    src_path = ROOT / "tests/data/motion/cmu_131_01_60f.bvh"
    src = motus.Motion.from_file(src_path)
    out = motus.complete(src, model=model, extend=1.0, steps=4)
    assert out.fps == 30 and out.frames == round(src.frames * 30 / src.fps) + 30
    r = subprocess.run([str(MOTUS), "complete", str(src_path), str(tmp_path / "cli.bvh"), "--extend", "1",
                        "--steps", "4"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out.to_bvh(tmp_path / "py.bvh")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    with pytest.raises(ValueError, match="fill"):
        model.complete(src, fill="9-3")
