"""Retrieval-augmented sampling (#32) through the `motus` package: render and the C API stream
(offline) take the same settings as the CLI and give its bytes; strength 0 is off; bad values
are one-line ValueErrors naming the parameter."""
import os
import subprocess
import sys

import numpy as np
import pytest
import soundfile as sf

from motus_pkg import MOTUS, ROOT, SPEECH, motus

LIBRARY = ROOT / "assets" / "library" / "beat2.safetensors"


@pytest.fixture(scope="module")
def model():
    return motus.Model()


def test_render_with_retrieval_is_the_clis_and_moves_off_the_plain_render(model, tmp_path):
    x = model.render(SPEECH, steps=4, retrieval="guide", retrieval_strength=0.6, library=str(LIBRARY))
    x.to_bvh(tmp_path / "py.bvh")
    out = tmp_path / "cli.bvh"
    r = subprocess.run([str(MOTUS), "render", "--audio", str(SPEECH), "--out-bvh", str(out), "--steps", "4",
                        "--retrieval", "guide", "--retrieval-strength", "0.6", "--library", str(LIBRARY)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "py.bvh").read_bytes() == out.read_bytes()
    plain = model.render(SPEECH, steps=4, retrieval="off")
    assert not np.array_equal(plain.rotations, x.rotations)
    zero = model.render(SPEECH, steps=4, retrieval="guide", retrieval_strength=0.0, library=str(LIBRARY))
    assert np.array_equal(plain.rotations, zero.rotations)


def test_offline_stream_with_retrieval_gives_the_render_motion(model):
    pcm, rate = sf.read(str(SPEECH), dtype="float32")
    x = model.render(pcm, rate, seed=2, retrieval="inpaint", retrieval_strength=0.5, library=str(LIBRARY))
    poses = []
    with model.stream("offline", seed=2, retrieval="inpaint", retrieval_strength=0.5, library=str(LIBRARY)) as s:
        assert s.feed(pcm, rate)
        s.finish()
        while (p := s.poll()) is not None:
            poses.append(p)
    rot = np.stack([p.rotations for p in poses])
    assert len(poses) == x.frames
    assert np.abs(np.sum(rot * x.rotations, axis=-1)).min() > 1 - 1e-5


@pytest.mark.parametrize("kwargs, name", [
    ({"retrieval": "rag"}, "retrieval"),
    ({"retrieval": "guide", "retrieval_strength": 1.5}, "retrieval_strength"),
    ({"retrieval": "guide", "library": "/nonexistent/lib.safetensors"}, "lib.safetensors"),
    ({"retrieval": "guide", "identity": "zeggs_actress"}, "zeggs_actress"),
])
def test_bad_retrieval_settings_are_one_line_errors(model, kwargs, name):
    kw = {"library": str(LIBRARY), **kwargs}
    with pytest.raises(ValueError) as e:
        model.render(SPEECH, steps=2, **kw)
    assert name in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ValueError) as e:
        model.stream("offline", **kw)
    assert name in str(e.value)


def test_a_models_default_retrieval_is_the_flags_and_steps_aside_where_the_library_cannot_serve(tmp_path):
    """The default in the model file (motus_train.export --file --retrieval) runs as the flags do;
    where it cannot run (the speaker has no capture in the library, no library at all) it steps
    aside, the bytes of off, instead of failing a render nobody asked retrieval of."""
    shipped = ROOT / "assets" / "models" / "default.safetensors"
    model = tmp_path / "with_default.safetensors"
    py = sys.executable
    r = subprocess.run([str(py), "-m", "motus_train.export", "--file", str(shipped), "--out", str(model),
                        "--retrieval", "guide", "--retrieval-strength", "0.6"],
                       cwd=ROOT / "training", capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr

    def render(name, *args, env=None):
        out = tmp_path / f"{name}.bvh"
        p = subprocess.run([str(MOTUS), "render", "--audio", str(SPEECH), "--out-bvh", str(out), "--steps", "4", *args],
                           capture_output=True, text=True, timeout=600, env=env)
        assert p.returncode == 0, p.stderr
        return out.read_bytes(), p.stderr

    by_default, _ = render("default", "--model", str(model), "--library", str(LIBRARY))
    by_flags, _ = render("flags", "--model", str(shipped), "--library", str(LIBRARY), "--retrieval", "guide",
                         "--retrieval-strength", "0.6")
    plain, _ = render("plain", "--model", str(shipped), "--retrieval", "off")
    assert by_default == by_flags and by_default != plain
    # zeggs_actress has no capture in the shipped library: the default steps aside ...
    z_default, log = render("z", "--model", str(model), "--identity", "zeggs_actress", "--library", str(LIBRARY))
    z_off, _ = render("zoff", "--model", str(shipped), "--identity", "zeggs_actress")
    assert z_default == z_off
    # ... as it does without a library; asked for, either is a one-line error naming the file.
    env = {**os.environ, "MOTUS_LIBRARY": str(tmp_path / "none.safetensors")}
    p = subprocess.run([str(MOTUS), "render", "--audio", str(SPEECH), "--out-bvh", str(tmp_path / "e.bvh"), "--steps",
                        "4", "--model", str(shipped), "--identity", "zeggs_actress", "--library", str(LIBRARY),
                        "--retrieval", "guide"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 1 and "zeggs_actress" in p.stderr and str(LIBRARY) in p.stderr
    none, _ = render("none", "--model", str(model), env=env)
    assert none == plain
    # A library named outright must exist, whatever the retrieval.
    p = subprocess.run([str(MOTUS), "render", "--audio", str(SPEECH), "--out-bvh", str(tmp_path / "e.bvh"),
                        "--model", str(model), "--library", str(tmp_path / "missing.safetensors")],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 1 and "missing.safetensors" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    m = motus.Model(str(model))
    for kw in ({}, {"retrieval": "guide"}):
        with pytest.raises(ValueError, match="missing.safetensors"):
            m.render(SPEECH, steps=4, library=str(tmp_path / "missing.safetensors"), **kw)
