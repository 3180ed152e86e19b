"""The C# binding (bindings/csharp) under Mono (Debian mono-mcs, mono-runtime) against the Linux
build's libmotus.so: the console sample, compiled with mcs, feeds the bundled speech at real-time
pace, polls 30 poses a second and prints bone rotations and vowels; the binding's calls and
exceptions are exercised by a small program compiled beside it."""
import math
import os
import pathlib
import re
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
CS = ROOT / "bindings" / "csharp"
MODEL = ROOT / "assets" / "models" / "default.safetensors"
SPEECH = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"
SECONDS = 4


def mono_env():
    e = dict(os.environ)
    e["LD_LIBRARY_PATH"] = str(BUILD / "lib") + os.pathsep + e.get("LD_LIBRARY_PATH", "")
    return e


def compile_cs(out, *sources):
    mcs = shutil.which("mcs")
    assert mcs, "mcs missing: scripts/setup installs mono-mcs"
    r = subprocess.run([mcs, "-warnaserror", f"-out:{out}", str(CS / "Motus.cs"), *map(str, sources)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def test_sample_prints_poses(tmp_path):
    exe = compile_cs(tmp_path / "motus-sample.exe", CS / "sample" / "Program.cs")
    assert (BUILD / "lib" / "libmotus.so").exists()
    r = subprocess.run(["mono", str(exe), str(MODEL), str(SPEECH), str(SECONDS)], capture_output=True, text=True,
                       timeout=300, env=mono_env())
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    pat = re.compile(r"pose t=([\d.]+) hips=\(([-\d.,]+)\) Head=\(([-\d.,]+)\) LeftUpperArm=\(([-\d.,]+)\) "
                     r"A=([\d.]+) I=([\d.]+) U=([\d.]+) E=([\d.]+) O=([\d.]+)")
    poses = [pat.match(ln) for ln in r.stdout.splitlines() if ln.startswith("pose ")]
    assert poses and all(poses), r.stdout[:2000]
    # 30 poses a second of speech, polled at real-time pace: most of them arrive in the run.
    assert 0.8 * 30 * SECONDS <= len(poses) <= 30 * SECONDS + 31, len(poses)
    times = [float(m.group(1)) for m in poses]
    assert all(b > a for a, b in zip(times, times[1:]))
    head = [[float(v) for v in m.group(3).split(",")] for m in poses]
    arm = [[float(v) for v in m.group(4).split(",")] for m in poses]
    for q in head + arm:
        assert abs(math.sqrt(sum(v * v for v in q)) - 1) < 0.01, q   # printed to 3 decimals
    vowels = [[float(m.group(i)) for i in range(5, 10)] for m in poses]
    assert all(0 <= v <= 1 for vs in vowels for v in vs)
    assert max(sum(vs) for vs in vowels) > 0.3, "the speech opens the mouth somewhere"
    assert max(abs(a - b) for a, b in zip(arm[0], arm[-1])) > 1e-3, "the arm moves"
    assert re.search(r"done: \d+ poses polled over 4\.00 s of speech", r.stdout)


API_CHECK = r"""
using System;
using Motus;
static class Check {
    static int Main(string[] a) {
        try { Model.Load(a[1]); Console.WriteLine("no exception"); return 1; }
        catch (MotusException e) { Console.WriteLine("load-error " + e.Status + ": " + e.Message); }
        using (var m = Model.Load(a[0])) {
            Console.WriteLine("bones " + Skeleton.BoneName(0) + " " + Skeleton.BoneParent(0) + " " + Skeleton.BoneName(Skeleton.BoneCount - 1));
            Console.WriteLine("expr " + Skeleton.ExpressionName(0) + " " + Skeleton.ExpressionNameVrm1(5));
            Console.WriteLine("emotion " + m.EmotionIndex("neutral"));
            try { m.EmotionIndex("no-such-emotion"); } catch (MotusException e) { Console.WriteLine("emotion-error " + e.Message); }
            using (var live = new SpeechStream(m)) {
                live.Guidance = 2.5f; live.Smoothing = 0;
                Console.WriteLine("guidance " + live.Guidance.ToString(System.Globalization.CultureInfo.InvariantCulture) + " smoothing " + live.Smoothing);
                try { live.Guidance = float.NaN; } catch (MotusException e) { Console.WriteLine("guidance-error " + e.Status + ": " + e.Message); }
                try { live.SetStyle(1000, 0); } catch (MotusException e) { Console.WriteLine("style-error " + e.Status); }
            }
            var p = SpeechStream.DefaultParams();
            p.Mode = Mode.Offline; p.SamplerSteps = 2;
            using (var s = new SpeechStream(m, p)) {
                var x = new float[16000];
                for (int i = 0; i < x.Length; ++i) x[i] = 0.3f * (float)Math.Sin(i * 0.05);
                x[100] = float.NaN;
                s.Feed(x, 16000);
                s.Finish();
                var pose = new Pose(); int n = 0;
                while (s.TryPoll(-1, pose)) ++n;
                Console.WriteLine("offline poses " + n + " nonfinite " + s.Stats.AudioNonfinite);
            }
        }
        return 0;
    }
}
"""


def test_binding_calls_and_exceptions(tmp_path):
    src = tmp_path / "Check.cs"
    src.write_text(API_CHECK)
    exe = compile_cs(tmp_path / "check.exe", src)
    bad = tmp_path / "broken.safetensors"
    bad.write_bytes(b"\x01" * 16)
    r = subprocess.run(["mono", str(exe), str(MODEL), str(bad)], capture_output=True, text=True, timeout=300,
                       env=mono_env())
    out = r.stdout
    assert r.returncode == 0, out + r.stderr
    assert re.search(r"load-error BadInput: .*broken\.safetensors", out), out   # motus_last_error's text
    assert "bones Hips -1 " in out
    assert "expr A blink" in out
    assert re.search(r"emotion \d+", out) and "emotion-error" in out
    assert "guidance 2.5 smoothing 0" in out
    assert "guidance-error InvalidArgument" in out and "style-error InvalidArgument" in out
    m = re.search(r"offline poses (\d+) nonfinite (\d+)", out)
    assert m and int(m.group(1)) >= 29 and int(m.group(2)) == 1, out
