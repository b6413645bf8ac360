"""`prepare` on a small synthetic corpus and on hand-made corrupted ones."""

import json
import shutil

import numpy as np
import pytest
from _training_data import need_corpus_tools
from scipy.io import wavfile

from gesticulate_trainer import bvh, dataset, resample, rotations
from gesticulate_trainer.cli import main
from gesticulate_trainer.prepare import PrepareError, find_pairs, prepare, split_pairs
from gesticulate_trainer.synth.corpus import CorpusConfig, build_corpus


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    need_corpus_tools()
    out = tmp_path_factory.mktemp("corpus24")
    # 24 fps like the Takeuchi corpus, so prepare has to resample.
    build_corpus(out, CorpusConfig(minutes=2.0, seed=11, takes=2, fps=24.0), progress=False)
    return out


@pytest.fixture(scope="module")
def prepared(corpus, tmp_path_factory):
    out = tmp_path_factory.mktemp("dataset")
    summary = prepare(corpus, out, dev_fraction=0.2, test_fraction=0.2, progress=False)
    return out, summary


def test_splits_are_by_utterance_and_cover_every_file(corpus, prepared):
    out, summary = prepared
    meta = json.loads((out / "dataset.json").read_text())
    manifest = json.loads((corpus / "corpus.json").read_text())
    utterance_of = {f["id"]: f["utterance"] for f in manifest["files"]}
    seen = {}
    for split, ids in meta["splits"].items():
        for file_id in ids:
            assert file_id not in seen
            seen[file_id] = split
    assert set(seen) == set(utterance_of)
    for file_id, split in seen.items():
        same = [i for i, u in utterance_of.items() if u == utterance_of[file_id]]
        assert {seen[i] for i in same} == {split}
    assert all(summary["splits"][s]["files"] > 0 for s in ("train", "dev", "test"))
    assert json.loads((out / "summary.json").read_text())["total"] == summary["total"]


def test_split_is_deterministic_and_depends_on_the_seed(corpus):
    pairs = find_pairs(corpus)
    a = split_pairs(pairs, 0.2, 0.2, seed=0)
    b = split_pairs(pairs, 0.2, 0.2, seed=0)
    c = split_pairs(pairs, 0.2, 0.2, seed=1)
    ids = {k: [p.file_id for p in v] for k, v in a.items()}
    assert ids == {k: [p.file_id for p in v] for k, v in b.items()}
    assert ids != {k: [p.file_id for p in v] for k, v in c.items()}


def test_motion_is_the_resampled_bvh_and_audio_is_aligned(corpus, prepared):
    out, _ = prepared
    train = dataset.load_split(out, "train")
    file_id = train.file_ids[0]
    audio, motion = train.file(0)
    clip = bvh.read_bvh(corpus / f"gesture{file_id}.bvh")
    assert clip.fps == pytest.approx(24.0)
    expected = resample.resample_rotvecs(bvh.model_rotvecs(clip), 24.0, 20.0)
    n = len(motion)
    assert abs(len(expected) - n) <= 1
    np.testing.assert_allclose(motion, expected[:n].reshape(n, 36), atol=1e-5)
    # Features come from the Rust extractor: ceil(duration / 50 ms) frames, cut to the motion.
    rate_hz, samples = wavfile.read(corpus / f"audio{file_id}.wav")
    assert n <= int(np.ceil(len(samples) / rate_hz / 0.05))
    assert audio.shape == (n, 3)
    assert train.labels.max() > 0


def test_stats_are_those_of_the_train_frames(prepared):
    out, _ = prepared
    train = dataset.load_split(out, "train")
    stats = dataset.load_stats(out)
    np.testing.assert_allclose(stats.audio_mean, train.audio.mean(axis=0), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(stats.motion_mean, train.motion.mean(axis=0), atol=1e-5)
    std = train.motion.std(axis=0)
    np.testing.assert_allclose(stats.motion_std, np.where(std < 1e-4, 1.0, std), rtol=1e-4)
    assert stats.joint_names[0] == "Spine" and len(stats.motion_mean) == 36
    windows = list(train.windows(34, 30))
    assert windows and all(b - a == 34 for a, b in windows)


def test_same_named_pairs_are_read_too(corpus, tmp_path):
    folder = tmp_path / "generic"
    folder.mkdir()
    for src in sorted(corpus.glob("gesture*.bvh"))[:2]:
        file_id = src.stem.removeprefix("gesture")
        shutil.copy(src, folder / f"take_{file_id}.bvh")
        shutil.copy(corpus / f"audio{file_id}.wav", folder / f"take_{file_id}.wav")
    summary = prepare(folder, tmp_path / "out", 0.0, 0.0, progress=False)
    assert summary["total"]["files"] == 2


def small_copy(corpus, folder, count=2):
    folder.mkdir()
    ids = []
    for src in sorted(corpus.glob("gesture*.bvh"))[:count]:
        file_id = src.stem.removeprefix("gesture")
        shutil.copy(src, folder / src.name)
        shutil.copy(corpus / f"audio{file_id}.wav", folder / f"audio{file_id}.wav")
        ids.append(file_id)
    return ids


def corrupt_missing_audio(folder, file_id):
    (folder / f"audio{file_id}.wav").unlink()
    return f"gesture{file_id}.bvh: missing pair"


def corrupt_extra_audio(folder, file_id):
    shutil.copy(folder / f"audio{file_id}.wav", folder / "audio99999.wav")
    return "audio99999.wav: missing pair, no BVH"


def corrupt_truncated_bvh(folder, file_id):
    path = folder / f"gesture{file_id}.bvh"
    path.write_text(path.read_text()[:700])
    return f"gesture{file_id}.bvh: line"


def corrupt_frame_time(folder, file_id):
    path = folder / f"gesture{file_id}.bvh"
    lines = path.read_text().splitlines()
    lines = ["Frame Time: 0.0" if ln.startswith("Frame Time") else ln for ln in lines]
    path.write_text("\n".join(lines) + "\n")
    return f"gesture{file_id}.bvh: wrong frame time"


def corrupt_missing_joint(folder, file_id):
    path = folder / f"gesture{file_id}.bvh"
    path.write_text(path.read_text().replace("JOINT LeftHand", "JOINT LeftPalm"))
    return "joints missing from the skeleton: LeftHand"


def corrupt_short_audio(folder, file_id):
    path = folder / f"audio{file_id}.wav"
    rate_hz, samples = wavfile.read(path)
    wavfile.write(path, rate_hz, samples[: len(samples) // 2])
    return f"audio{file_id}.wav: audio shorter than motion"


def corrupt_not_audio(folder, file_id):
    (folder / f"audio{file_id}.wav").write_bytes(b"this is not a wav file")
    return f"audio{file_id}.wav"


CORRUPTIONS = {
    f.__name__.removeprefix("corrupt_"): f
    for f in (
        corrupt_missing_audio,
        corrupt_extra_audio,
        corrupt_truncated_bvh,
        corrupt_frame_time,
        corrupt_missing_joint,
        corrupt_short_audio,
        corrupt_not_audio,
    )
}


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_corrupted_corpus_gives_a_clear_error(corpus, tmp_path, capsys, name):
    folder = tmp_path / "bad"
    ids = small_copy(corpus, folder)
    message = CORRUPTIONS[name](folder, ids[-1])
    with pytest.raises(PrepareError, match=message.replace(".", r"\.")):
        prepare(folder, tmp_path / "out", progress=False)
    # The command line says the same in one line, without a traceback.
    code = main(["prepare", str(folder), str(tmp_path / "out2"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert message.split(":")[0] in err


def test_skip_bad_keeps_the_good_files(corpus, tmp_path):
    folder = tmp_path / "bad"
    ids = small_copy(corpus, folder, count=3)
    corrupt_missing_joint(folder, ids[0])
    summary = prepare(folder, tmp_path / "out", 0.0, 0.0, skip_bad=True, progress=False)
    assert summary["total"]["files"] == 2
    assert len(summary["skipped"]) == 1 and "LeftHand" in summary["skipped"][0]


def test_motion_much_shorter_than_audio_is_reported(corpus, tmp_path):
    folder = tmp_path / "fast"
    ids = small_copy(corpus, folder, count=1)
    path = folder / f"gesture{ids[0]}.bvh"
    # Claim 40 fps for 24 fps motion: the motion now covers 60% of the audio.
    lines = path.read_text().splitlines()
    lines = ["Frame Time: 0.025" if ln.startswith("Frame Time") else ln for ln in lines]
    path.write_text("\n".join(lines) + "\n")
    summary = prepare(folder, tmp_path / "out", 0.0, 0.0, progress=False)
    assert len(summary["warnings"]) == 1 and "wrong frame time?" in summary["warnings"][0]
    clean = prepare(corpus, tmp_path / "out2", 0.2, 0.2, progress=False)
    assert clean["warnings"] == []


def test_reads_the_full_51_joint_takeuchi_hierarchy_at_100_fps(corpus, tmp_path, shared_asset):
    """A file shaped like the real corpus: 51 joints, ZXY channels, 100 fps."""
    hierarchy_path = shared_asset("motion/takeuchi_hierarchy_full.txt")
    full = bvh.read_bvh(hierarchy_path, require_motion=False)
    source_id = sorted(corpus.glob("gesture*.bvh"))[0].stem.removeprefix("gesture")
    take = bvh.model_rotvecs(bvh.read_bvh(corpus / f"gesture{source_id}.bvh"))
    at_100 = resample.resample_rotvecs(take, 24.0, 100.0)
    euler = rotations.rotvec_to_euler(at_100, "ZXY")
    full.motion = np.zeros((len(at_100), full.motion.shape[1]))
    for j, name in enumerate(bvh.skeleton.MODEL_JOINTS):
        start = full.channel_start(full.joint_index(name))
        full.motion[:, start : start + 3] = euler[:, j]
    full.frame_time_s = 0.01
    folder = tmp_path / "takeuchi"
    folder.mkdir()
    bvh.write_bvh(folder / "gesture1093.bvh", full)
    shutil.copy(corpus / f"audio{source_id}.wav", folder / "audio1093.wav")
    prepare(folder, tmp_path / "out", 0.0, 0.0, progress=False)
    motion = dataset.load_split(tmp_path / "out", "train").motion
    expected = resample.resample_rotvecs(take, 24.0, 20.0)[: len(motion)].reshape(-1, 36)
    # Every 20 fps instant is a 100 fps frame, slerped from the same 24 fps neighbours, so
    # 24 -> 100 -> 20 fps equals 24 -> 20 fps up to the BVH's 6 decimals.
    angle = rotations.geodesic_angle_rad(
        rotations.rotvec_to_quat(motion.reshape(-1, 12, 3)),
        rotations.rotvec_to_quat(expected.reshape(-1, 12, 3)),
    )
    assert np.degrees(angle).max() < 1e-3
