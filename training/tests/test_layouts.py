"""Corpus build from the published release layouts (BEAT2, BEAT v1, ZEGGS), on the real files of
../shared/data linked into those layouts."""
from pathlib import Path

import pytest

from motus_train import corpus_build, layouts
from motus_train.config import DEFAULT_EMOTIONS

SHARED = Path(__file__).resolve().parents[3] / "shared" / "data"
pytestmark = pytest.mark.skipif(not SHARED.exists(), reason="../shared/data not present")


def link(dst: Path, src: Path):
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.symlink_to(src)


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    root = tmp_path_factory.mktemp("releases")
    lang = root / "beat_v2.0.0" / "beat_english_v2.0.0"
    for take in ("2_scott_0_1_1", "2_scott_0_2_2"):
        link(lang / "smplxflame_30" / f"{take}.npz", SHARED / "paired" / "beat2" / f"{take}.npz")
        link(lang / "wave16k" / f"{take}.wav", SHARED / "paired" / "beat2" / f"{take}.wav")
    (lang / "train_test_split.csv").write_text("id,type\n2_scott_0_1_1,train\n2_scott_0_2_2,test\n")
    z = root / "ZeroEGGS" / "data" / "original"
    for f in ("067_Speech_2_x_1_0.bvh", "067_Speech_2_x_1_0.wav", "001_Neutral_0_x_1_0.npy", "001_Neutral_0_x_1_0.wav",
              "001_Neutral_0_mirror_x_1_0.npy", "001_Neutral_0_mirror_x_1_0.wav"):
        link(z / f, SHARED / "paired" / "zeggs" / f)
    # BEAT v1 keeps <speaker>/<take>.bvh + .wav; a real BVH under a BEAT name exercises the layout rules
    link(root / "beat_english_v0.2.1" / "1" / "1_wayne_0_1_1.bvh", SHARED / "motion" / "cmu" / "131_01.bvh")
    link(root / "beat_english_v0.2.1" / "1" / "1_wayne_0_1_1.wav", SHARED / "paired" / "beat2" / "2_scott_0_3_3.wav")
    (root / "ZeroEGGS" / "README.md").write_text("not motion\n")
    return root


def test_discover_reads_each_layout(release):
    takes = {t.name: t for t in layouts.discover(release)}
    assert set(takes) == {"2_scott_0_1_1", "2_scott_0_2_2", "067_Speech_2_x_1_0", "001_Neutral_0_x_1_0",
                          "001_Neutral_0_mirror_x_1_0", "1_wayne_0_1_1"}
    b = takes["2_scott_0_2_2"]
    assert (b.source, b.reader, b.identity, b.split) == ("beat2", "smplx", "beat2_scott", "val")
    assert b.wav.name == "2_scott_0_2_2.wav" and b.wav.parent.name == "wave16k"
    assert takes["2_scott_0_1_1"].split == "train"
    m = takes["001_Neutral_0_mirror_x_1_0"]
    assert (m.source, m.reader, m.group) == ("zeggs", "zeggs9", "001_Neutral_0_x_1_0")
    assert takes["067_Speech_2_x_1_0"].style == "speech" and takes["067_Speech_2_x_1_0"].wav is not None
    assert (takes["1_wayne_0_1_1"].source, takes["1_wayne_0_1_1"].identity) == ("beat", "beat_wayne")


def test_styles_that_are_emotions(tmp_path):
    t = layouts.classify(tmp_path / "012_Happy_0_x_1_0.bvh")
    assert corpus_build.emotion_of(t.style) == DEFAULT_EMOTIONS.index("happy")
    t = layouts.classify(tmp_path / "050_Oration_1_x_1_0.bvh")
    assert corpus_build.emotion_of(t.style) == DEFAULT_EMOTIONS.index("neutral")
    assert layouts.classify(tmp_path / "notes.npy") is None


def test_build_from_release_layouts(release, tmp_path):
    c = corpus_build.build([release], tmp_path / "cache", log=lambda *_: None,
                           val_files={"001_Neutral_0_x_1_0"})
    val = {x.name for x in c.val}
    # the BEAT2 CSV's test take, the named ZEGGS take and its mirror (never split apart)
    assert val == {"2_scott_0_2_2", "001_Neutral_0_x_1_0", "001_Neutral_0_mirror_x_1_0"}
    assert {x.name for x in c.train} == {"2_scott_0_1_1", "067_Speech_2_x_1_0", "1_wayne_0_1_1"}
    assert "beat_wayne" in c.identities and c.identities[:2] == ["beat2_scott", "zeggs_actress"]
    for x in c.train + c.val:
        assert x.audio is not None and len(x.audio) == x.frames and x.audio.shape[1] == 109
        assert c.identities[x.identity] == {"beat2": "beat2_scott", "zeggs": "zeggs_actress", "beat": "beat_wayne"}[x.source]
    beat2 = next(x for x in c.train if x.name == "2_scott_0_1_1")
    assert abs(beat2.frames - 1906) <= 1                 # 63.5 s at 30 fps, speech as long
    zeggs = next(x for x in c.val if x.name == "001_Neutral_0_x_1_0")
    assert abs(zeggs.frames - 7286 // 2) <= 2             # 60 -> 30 fps
    assert (tmp_path / "cache" / "corpus.pkl").exists()


def test_bad_split_file_is_named(tmp_path):
    lang = tmp_path / "beat_english_v2.0.0"
    link(lang / "smplxflame_30" / "2_scott_0_1_1.npz", SHARED / "paired" / "beat2" / "2_scott_0_1_1.npz")
    (lang / "train_test_split.csv").write_text("name,split\nx,train\n")
    with pytest.raises(ValueError, match="train_test_split.csv: expected the columns id,type"):
        layouts.discover(tmp_path)
