"""`inspect`: pictures and statistics of a BVH file or a corpus folder."""

import json

import pytest
from _training_data import need_corpus_tools

from gesticulate_trainer.cli import main
from gesticulate_trainer.synth.corpus import CorpusConfig, build_corpus

PNG_MAGIC = b"\x89PNG"


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    need_corpus_tools()
    out = tmp_path_factory.mktemp("corpus")
    build_corpus(out, CorpusConfig(minutes=0.3, seed=2, takes=1), progress=False)
    return out


def test_file_statistics_and_pictures(corpus, tmp_path, capsys):
    strip, timeline, report = tmp_path / "s.png", tmp_path / "t.png", tmp_path / "r.json"
    args = ["inspect", str(corpus / "gesture00001.bvh"), "--strip", str(strip)]
    args += ["--timeline", str(timeline), "--json", str(report), "--frames", "6"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "still frames" in out and "prosodic peaks" in out and "gesture units" in out
    assert strip.read_bytes()[:4] == PNG_MAGIC and timeline.read_bytes()[:4] == PNG_MAGIC
    stats = json.loads(report.read_text())["stats"]
    assert stats["still_fraction_silence"] > 0.9
    assert stats["frames"] > 100


def test_folder_statistics(corpus, capsys):
    assert main(["inspect", str(corpus)]) == 0
    out = capsys.readouterr().out
    assert "gesture units per family" in out and "labelled apex - peak" in out


def test_any_bvh_can_be_drawn(tmp_path, capsys, shared_asset):
    path = shared_asset("motion/cmu_pirouette.bvh")
    gif, strip = tmp_path / "a.gif", tmp_path / "b.png"
    assert main(["inspect", str(path), "--gif", str(gif), "--seconds", "0.3"]) == 0
    assert gif.read_bytes()[:3] == b"GIF"
    assert "43 joints" in capsys.readouterr().out
    assert main(["inspect", str(path), "--strip", str(strip), "--as-model"]) == 0
    assert strip.read_bytes()[:4] == PNG_MAGIC
    assert "no speech found" in capsys.readouterr().out


def test_missing_path_is_a_clear_error(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "nope.bvh")]) == 1
    assert "nope.bvh: no such file or folder" in capsys.readouterr().err
