"""`motus batch` and motus.render_many: a 20-item manifest with 2 bad items writes 18 outputs and a
failures file of 2 lines and exits 1; a re-run renders nothing; the outputs are those of
`motus render` for the same settings; bad manifests are refused in one line."""
import json
import os
import subprocess

import numpy as np
import pytest

from motus_pkg import MOTUS, cut_clips, motus


def run_batch(*args, timeout=900):
    return subprocess.run([str(MOTUS), "batch", *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    clips = cut_clips(d, 18, seconds=2.0)
    lines = ["audio,id,seed,emotion,outputs"]
    for i, c in enumerate(clips):
        lines.append(f"{c.name},item{i:02d},{i},{'happy' if i % 3 == 0 else ''},{'bvh;npz' if i % 2 == 0 else ''}")
    lines.append("missing.wav,gone,1,,")                 # no such file
    lines.append(f"{clips[0].name},badstyle,1,furious,")  # not an emotion of the model
    (d / "m.csv").write_text("\n".join(lines) + "\n")
    return d / "m.csv"


def outputs_of(folder):
    return sorted(p.name for p in folder.iterdir() if p.suffix in (".bvh", ".npz", ".mp4"))


def test_batch_renders_the_good_items_lists_the_bad_and_exits_1(manifest, tmp_path):
    out = tmp_path / "out"
    r = run_batch(manifest, "--out", out, "--progress", "always")
    assert r.returncode == 1, r.stderr
    names = outputs_of(out)
    assert len([n for n in names if n.endswith(".bvh")]) == 18
    assert len([n for n in names if n.endswith(".npz")]) == 9
    fails = [json.loads(l) for l in (out / "failures.jsonl").read_text().splitlines()]
    assert sorted(f["id"] for f in fails) == ["badstyle", "gone"]
    reasons = {f["id"]: f["error"] for f in fails}
    assert "missing.wav" in reasons["gone"] and "furious" in reasons["badstyle"]
    assert all("\n" not in e for e in reasons.values())
    assert "18 rendered, 0 already done, 2 failed" in r.stdout
    assert "batch:" in r.stderr and "items" in r.stderr  # the progress line
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]

    # Each output is what `motus render` writes with the item's settings.
    ref = tmp_path / "ref.bvh"
    subprocess.run([str(MOTUS), "render", "--audio", str(manifest.parent / "clip03.wav"), "--seed", "3",
                    "--emotion", "happy", "--out-bvh", str(ref)], check=True, capture_output=True, timeout=600)
    assert (out / "item03.bvh").read_bytes() == ref.read_bytes()
    z = np.load(out / "item00.npz")
    assert z["rotations"].shape[1:] == (52, 4) and z["face"].shape[0] == z["rotations"].shape[0]

    # A re-run renders nothing and touches no output.
    stamps = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}
    r2 = run_batch(manifest, "--out", out)
    assert r2.returncode == 1
    assert "0 rendered, 18 already done, 2 failed" in r2.stdout
    for name in names:
        assert (out / name).stat().st_mtime_ns == stamps[name]
    journal = [json.loads(l) for l in (out / ".motus-batch/journal.jsonl").read_text().splitlines()]
    written = [w for j in journal for w in j["written"]]
    assert len(written) == len(set(written)) == 27  # every output committed once, over both runs

    # Once the bad items are fixed, the batch passes and the failures file goes.
    good = manifest.read_text().splitlines()[:-2]
    fixed = manifest.parent / "fixed.csv"
    fixed.write_text("\n".join(good) + "\n")
    r3 = run_batch(fixed, "--out", out)
    assert r3.returncode == 0, r3.stdout + r3.stderr
    assert not (out / "failures.jsonl").exists()


def test_jsonl_manifest_and_python_render_many_match_the_cli(manifest, tmp_path):
    d = manifest.parent
    items = [{"audio": str(d / f"clip{i:02d}.wav"), "id": f"j{i}", "seed": i, "outputs": ["bvh"]} for i in range(4)]
    (tmp_path / "m.jsonl").write_text("\n".join(json.dumps(i) for i in items) + "\n")
    r = run_batch(tmp_path / "m.jsonl", "--out", tmp_path / "cli", "--workers", "2")
    assert r.returncode == 0, r.stderr
    res = motus.render_many(items + [{"audio": str(d / "nope.wav"), "id": "bad"}], tmp_path / "py", workers=2,
                            progress=False)
    assert [x["status"] for x in res] == ["rendered"] * 4 + ["failed"]
    for i in range(4):
        assert (tmp_path / "py" / f"j{i}.bvh").read_bytes() == (tmp_path / "cli" / f"j{i}.bvh").read_bytes()
    assert len((tmp_path / "py" / "failures.jsonl").read_text().splitlines()) == 1
    again = motus.render_many(items, tmp_path / "py", workers=2, progress=False)
    assert [x["status"] for x in again] == ["skipped"] * 4
    assert not (tmp_path / "py" / "failures.jsonl").exists()


@pytest.mark.parametrize("text,expect", [
    ("audio,id,emtion\nx.wav,a,happy\n", "'emtion' is not a manifest column"),
    ("id,seed\na,1\n", "no 'audio' column"),
    ("\n\n", "empty manifest"),
    ('{"audio": "x.wav", "sed": 3}\n', "sed"),
])
def test_bad_manifests_are_refused_in_one_line(tmp_path, text, expect):
    m = tmp_path / ("m.jsonl" if text.startswith("{") else "m.csv")
    m.write_text(text)
    r = run_batch(m, "--out", tmp_path / "o")
    assert r.returncode in (1, 2), r.stderr
    assert expect in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_batch_usage_errors(tmp_path):
    r = run_batch(tmp_path / "none.csv", "--out", tmp_path / "o")
    assert r.returncode == 1 and "none.csv" in r.stderr
    m = tmp_path / "m.csv"
    m.write_text("audio\nx.wav\n")
    r = run_batch(m, "--out", tmp_path / "o", "--outputs", "gif")
    assert r.returncode == 1 and "gif" in r.stderr
    r = run_batch(m, "--out", tmp_path / "o", "--emotion", "furious")
    assert r.returncode == 1 and "furious" in r.stderr


def test_batch_mp4_has_every_frame_and_the_speech(manifest, tmp_path):
    clip = manifest.parent / "clip01.wav"
    (tmp_path / "m.csv").write_text(f"audio,id,outputs\n{clip},v,mp4;bvh\n")
    r = run_batch(tmp_path / "m.csv", "--out", tmp_path / "o", "--size", "320x240")
    assert r.returncode == 0, r.stderr
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-show_entries",
                            "stream=codec_type,nb_read_frames,width,height", "-of", "json", str(tmp_path / "o" / "v.mp4")],
                           capture_output=True, text=True, check=True)
    streams = json.loads(probe.stdout)["streams"]
    video = [s for s in streams if s["codec_type"] == "video"][0]
    frames = (tmp_path / "o" / "v.bvh").read_text().split("Frames:")[1].split()[0]
    assert (video["width"], video["height"], int(video["nb_read_frames"])) == (320, 240, int(frames))
    assert any(s["codec_type"] == "audio" for s in streams)
