"""libmotus's offline mode, driven through ctypes as a host application would (include/motus.h's
structs, the shared library from the build): the whole file fed in one call, then every pose
polled. It must be the motion `motus render` writes for the same audio, seed and steps (up to the
BVH's decimal rounding), with the face `render --out-face` writes (presets, Look* and the gaze from
motus_stream_get_gaze), and in live mode the same buffer fed at once must be reported, not
silently dropped."""
import ctypes as C
import os
import pathlib

import numpy as np
import pytest
import soundfile as sf

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MODEL = pathlib.Path(os.environ.get("MOTUS_TEST_MODEL", ROOT / "assets/models/default.safetensors"))

import subprocess

BONES = 52
SPEECH = ROOT / "assets/samples/beat2_scott_excerpt.wav"


class Params(C.Structure):
    _fields_ = [("size", C.c_size_t), ("threads", C.c_int), ("sampler_steps", C.c_int), ("guidance", C.c_float), ("emotion", C.c_int),
                ("identity", C.c_int), ("seed", C.c_uint64), ("space", C.c_int), ("mode", C.c_int),
                ("retrieval", C.c_int), ("retrieval_strength", C.c_float), ("library", C.c_char_p)]


class Pose(C.Structure):
    _fields_ = [("time", C.c_double), ("root_position", C.c_float * 3), ("rotations", (C.c_float * 4) * BONES), ("expressions", C.c_float * 10)]


class Stats(C.Structure):
    _fields_ = [("size", C.c_size_t), ("latency_ms", C.c_double), ("median_latency_ms", C.c_double), ("deadline_misses", C.c_uint64),
                ("poses_out", C.c_uint64), ("audio_dropped", C.c_uint64), ("audio_nonfinite", C.c_uint64),
                ("audio_clipped", C.c_uint64), ("poses_dropped", C.c_uint64), ("sampler_steps", C.c_int),
                ("guidance", C.c_float)]

    def __init__(self):
        super().__init__()
        self.size = C.sizeof(Stats)


class Gaze(C.Structure):
    _fields_ = [("size", C.c_size_t), ("yaw_deg", C.c_float), ("pitch_deg", C.c_float), ("look", C.c_float * 4),
                ("left_eye", C.c_float * 4), ("right_eye", C.c_float * 4)]

    def __init__(self):
        super().__init__()
        self.size = C.sizeof(Gaze)


class ModelInfo(C.Structure):
    _fields_ = [("size", C.c_size_t), ("offline_steps", C.c_int), ("live_steps", C.c_int),
                ("offline_guidance", C.c_float), ("live_guidance", C.c_float), ("smooth_hz", C.c_float),
                ("emotions", C.c_int), ("identities", C.c_int), ("fps", C.c_int), ("live_smooth_hz", C.c_float)]


@pytest.fixture(scope="module")
def lib():
    so = BUILD / "lib" / "libmotus.so"
    if not so.exists():
        pytest.fail(f"{so} not built")
    L = C.CDLL(str(so))
    L.motus_default_params.restype = Params
    L.motus_stream_feed_audio.argtypes = [C.c_void_p, C.POINTER(C.c_float), C.c_size_t, C.c_int]
    L.motus_stream_finish.argtypes = [C.c_void_p]
    L.motus_stream_poll_pose.argtypes = [C.c_void_p, C.c_double, C.POINTER(Pose)]
    L.motus_last_error.argtypes = [C.c_void_p]
    L.motus_last_error.restype = C.c_char_p
    L.motus_model_load.argtypes = [C.c_char_p, C.POINTER(C.c_void_p)]
    L.motus_model_free.argtypes = [C.c_void_p]
    L.motus_model_info_get.argtypes = [C.c_void_p, C.POINTER(ModelInfo)]
    L.motus_stream_create.argtypes = [C.c_void_p, C.POINTER(Params), C.POINTER(C.c_void_p)]
    L.motus_stream_get_stats.argtypes = [C.c_void_p, C.POINTER(Stats)]
    L.motus_stream_free.argtypes = [C.c_void_p]
    L.motus_stream_get_gaze.argtypes = [C.c_void_p, C.POINTER(Gaze)]
    return L


def create(lib, mode, steps, seed):
    p = lib.motus_default_params()
    p.threads, p.sampler_steps, p.seed, p.space, p.mode = 2, steps, seed, 1, mode  # canonical space
    model, ctx = C.c_void_p(), C.c_void_p()
    assert lib.motus_model_load(str(MODEL).encode(), C.byref(model)) == 0, lib.motus_last_error(None)
    st = lib.motus_stream_create(model, C.byref(p), C.byref(ctx))
    lib.motus_model_free(model)  # the stream keeps its own reference
    assert st == 0, lib.motus_last_error(None)
    return ctx


def test_offline_mode_is_the_motion_render_writes(lib, tmp_path):
    from motus_train.native import load_native
    mn = load_native("motion_native")
    audio, rate = sf.read(str(SPEECH), dtype="float32")
    audio = np.ascontiguousarray(audio[: rate * 12])  # 12 s: two 300-frame windows and a seam
    wav = tmp_path / "speech.wav"
    sf.write(str(wav), audio, rate, subtype="FLOAT")

    ctx = create(lib, 1, 4, 7)
    ptr = audio.ctypes.data_as(C.POINTER(C.c_float))
    assert lib.motus_stream_feed_audio(ctx, ptr, audio.size, rate) == 0, lib.motus_last_error(ctx)
    assert lib.motus_stream_finish(ctx) == 0
    pose, roots, quats, faces, gaze = Pose(), [], [], [], Gaze()
    while lib.motus_stream_poll_pose(ctx, -1.0, C.byref(pose)) == 0:
        roots.append(list(pose.root_position))
        quats.append(np.ctypeslib.as_array(pose.rotations).copy())
        assert lib.motus_stream_get_gaze(ctx, C.byref(gaze)) == 0, lib.motus_last_error(ctx)
        faces.append(list(pose.expressions) + list(gaze.look) + [gaze.yaw_deg, gaze.pitch_deg])
    stats = Stats()
    assert lib.motus_stream_get_stats(ctx, C.byref(stats)) == 0
    lib.motus_stream_free(ctx)
    assert stats.audio_dropped == 0 and stats.poses_dropped == 0
    assert len(roots) == 12 * 30

    out, face_csv = tmp_path / "render.bvh", tmp_path / "face.csv"
    r = subprocess.run([str(BUILD / "bin" / "motus"), "render", "--model", str(MODEL), "--audio", str(wav),
                        "--out-bvh", str(out), "--out-face", str(face_csv), "--steps", "4", "--seed", "7", "--threads", "2"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    # The face too: the presets, the Look* weights and the gaze are render's, frame for frame (the
    # CSV keeps 4 and 3 decimals), and the eyes move.
    rendered = np.loadtxt(face_csv, delimiter=",", skiprows=1)[:, 1:]
    polled = np.array(faces)
    assert rendered.shape == polled.shape
    assert np.abs(rendered - polled).max() < 2e-3
    assert np.mean(np.abs(np.diff(polled[:, -2:], axis=0)).max(axis=1) > 0.1) > 0.2
    # The BVH's text and the reader's retargeting round a pose by up to ~0.04 degrees (the same
    # data written and read back twice differs that much), so "the same motion" is: within 0.1
    # degree on every bone of every frame, while another seed differs by degrees.
    a = mn.read_bvh(str(out))
    q = np.array(quats, np.float64)
    assert a["quats"].shape == q.shape

    def angle_deg(x, y):
        return np.degrees(2 * np.arccos(np.abs(np.sum(x * y, axis=-1)).clip(0, 1)))

    assert angle_deg(a["quats"], q).max() < 0.1
    assert np.abs(a["root"] - np.array(roots)).max() < 1e-4
    other = tmp_path / "seed8.bvh"
    r = subprocess.run([str(BUILD / "bin" / "motus"), "render", "--model", str(MODEL), "--audio", str(wav),
                        "--out-bvh", str(other), "--steps", "4", "--seed", "8", "--threads", "2"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert angle_deg(mn.read_bvh(str(other))["quats"], q).max() > 1.0


def test_live_mode_reports_a_buffer_fed_faster_than_real_time(lib):
    audio, rate = sf.read(str(SPEECH), dtype="float32")
    audio = np.ascontiguousarray(np.tile(audio, 2)[: rate * 12])
    ctx = create(lib, 0, 2, 0)
    st = lib.motus_stream_feed_audio(ctx, audio.ctypes.data_as(C.POINTER(C.c_float)), audio.size, rate)
    assert st == -7, st  # MOTUS_ERR_AUDIO_DROPPED
    assert b"full" in lib.motus_last_error(ctx)
    stats = Stats()
    lib.motus_stream_get_stats(ctx, C.byref(stats))
    assert 3 * rate <= stats.audio_dropped <= 4 * rate  # 12 s into a queue of 8.19 s
    lib.motus_stream_free(ctx)


def with_config(src, dst, **fields):
    """A copy of a model file with motus.config fields changed (the header is rewritten; the
    tensor offsets are relative to the data that follows it, so they stay valid)."""
    import json
    raw = pathlib.Path(src).read_bytes()
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8:8 + n])
    cfg = json.loads(header["__metadata__"]["motus.config"])
    cfg.update(fields)
    header["__metadata__"]["motus.config"] = json.dumps(cfg)
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 8)
    pathlib.Path(dst).write_bytes(len(text).to_bytes(8, "little") + text + raw[8 + n:])


def test_zero_steps_and_negative_guidance_are_the_model_files_defaults(lib, tmp_path):
    # A host that leaves sampler_steps = 0 and guidance < 0 gets what the model file says for the
    # mode, not a constant of the library (before 0.3 it got 6 / 25 whatever the file said).
    tiny = ROOT / "tests/data/stream_tiny_random.safetensors"
    model_path = tmp_path / "custom_defaults.safetensors"
    with_config(tiny, model_path, offline_steps=4, live_steps=3, guidance=2.5, live_guidance=1.5, smooth_hz=4.0,
                live_smooth_hz=2.5)
    model = C.c_void_p()
    assert lib.motus_model_load(str(model_path).encode(), C.byref(model)) == 0, lib.motus_last_error(None)
    info = ModelInfo()
    info.size = C.sizeof(ModelInfo)
    assert lib.motus_model_info_get(model, C.byref(info)) == 0
    assert (info.offline_steps, info.live_steps, info.offline_guidance, info.live_guidance) == (4, 3, 2.5, 1.5)
    assert (info.smooth_hz, info.live_smooth_hz) == (4.0, 2.5)
    seen = {}
    for mode in (0, 1):  # live, offline
        p = lib.motus_default_params()
        assert p.size == C.sizeof(Params) and p.sampler_steps == 0 and p.guidance < 0
        p.threads, p.mode = 1, mode
        stream = C.c_void_p()
        assert lib.motus_stream_create(model, C.byref(p), C.byref(stream)) == 0, lib.motus_last_error(None)
        stats = Stats()
        assert lib.motus_stream_get_stats(stream, C.byref(stats)) == 0
        hz = C.c_float()
        assert lib.motus_stream_get_smoothing(stream, C.byref(hz)) == 0
        seen[mode] = (stats.sampler_steps, round(stats.guidance, 3), hz.value)
        lib.motus_stream_free(stream)
    lib.motus_model_free(model)
    assert seen == {0: (3, 1.5, 2.5), 1: (4, 2.5, 4.0)}
    # A file that says something impossible is refused by name.
    bad = tmp_path / "bad_steps.safetensors"
    with_config(tiny, bad, live_steps=0)
    assert lib.motus_model_load(str(bad).encode(), C.byref(model)) == -2
    assert b"live_steps" in lib.motus_last_error(None)
    with_config(tiny, bad, live_smooth_hz=15.0)  # at or past the Nyquist rate of 30 fps
    assert lib.motus_model_load(str(bad).encode(), C.byref(model)) == -2
    assert b"live_smooth_hz" in lib.motus_last_error(None)
