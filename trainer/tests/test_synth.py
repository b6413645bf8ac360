"""The synthetic gesture corpus: determinism, speech alignment, phases and modes."""

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from _training_data import need_corpus_tools
from conftest import find_shared_asset

from gesticulate_trainer import bvh, motion_stats, resample, rotations
from gesticulate_trainer.features import (
    model_features,
)
from gesticulate_trainer.synth import gestures, poses
from gesticulate_trainer.synth.corpus import CorpusConfig, build_corpus


def need_speech(name: str) -> Path:
    return find_shared_asset(f"speech/{name}")


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    need_corpus_tools()
    out = tmp_path_factory.mktemp("corpus")
    build_corpus(out, CorpusConfig(minutes=1.0, seed=3, takes=2), progress=False)
    return out


@pytest.fixture(scope="module")
def jfk_features():
    need_corpus_tools(espeak=False)
    return model_features(need_speech("jfk_ask_not_16k.wav"))


def corpus_files(folder):
    for path in sorted(folder.glob("gesture*.bvh")):
        file_id = path.stem.removeprefix("gesture")
        yield (
            bvh.model_rotvecs(bvh.read_bvh(path)),
            folder / f"audio{file_id}.wav",
            json.loads((folder / f"gesture{file_id}.json").read_text()),
        )


def test_corpus_layout_and_manifest(corpus):
    manifest = json.loads((corpus / "corpus.json").read_text())
    files = manifest["files"]
    assert manifest["summary"]["minutes"] >= 1.0
    assert len(files) == len(list(corpus.glob("gesture*.bvh"))) == len(list(corpus.glob("*.wav")))
    # Two takes of each utterance share the audio but not the gesture.
    first, second = files[0]["id"], files[1]["id"]
    assert files[0]["utterance"] == files[1]["utterance"]
    assert (corpus / f"audio{first}.wav").read_bytes() == (
        corpus / f"audio{second}.wav"
    ).read_bytes()
    assert (corpus / f"gesture{first}.bvh").read_bytes() != (
        corpus / f"gesture{second}.bvh"
    ).read_bytes()
    clip = bvh.read_bvh(corpus / f"gesture{first}.bvh")
    assert clip.fps == pytest.approx(20.0)
    assert [j.name for j in clip.joints][1:] == list(bvh.skeleton.MODEL_JOINTS)


def test_same_seed_reproduces_and_other_seed_differs(tmp_path):
    need_corpus_tools()
    runs = {}
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        build_corpus(tmp_path / name, CorpusConfig(minutes=0.15, seed=seed), progress=False)
        runs[name] = (tmp_path / name / "gesture00001.bvh").read_bytes()
    assert runs["a"] == runs["b"]
    assert runs["a"] != runs["c"]
    assert (tmp_path / "a" / "audio00001.wav").read_bytes() != (
        tmp_path / "c" / "audio00001.wav"
    ).read_bytes()


def test_still_in_silence_and_moving_in_speech(corpus):
    voiced, silence, still_silence, still_voiced = [], [], [], []
    for motion, wav, _ in corpus_files(corpus):
        stats = motion_stats.motion_stats(motion, model_features(wav))
        if stats.silence_frames:
            silence.append(stats.mean_speed_silence_cm_s)
            still_silence.append(stats.still_fraction_silence)
        voiced.append(stats.mean_speed_voiced_cm_s)
        still_voiced.append(stats.still_fraction_voiced)
    assert silence, "the corpus should have pauses of over 2 s"
    assert np.mean(still_silence) > 0.97
    assert np.mean(silence) < 2.5
    assert np.mean(voiced) > 10 * np.mean(silence)
    assert np.mean(still_voiced) < 0.6


def test_strokes_land_on_prosodic_peaks(corpus):
    offsets, within, chance = [], [], []
    for motion, wav, labels in corpus_files(corpus):
        for unit in labels["units"]:
            offsets += [a - p for a, p in zip(unit["apex_s"], unit["stroke_peaks_s"], strict=True)]
        stats = motion_stats.motion_stats(motion, model_features(wav))
        within.append(stats.within_100ms_fraction)
        chance.append(stats.chance_within_100ms_fraction)
    offsets = np.array(offsets)
    assert len(offsets) > 20
    # By construction: apex = peak + anticipation jitter in [-60, +30] ms.
    assert np.all((offsets >= -0.061) & (offsets <= 0.031))
    # Seen from the motion alone, apexes sit near peaks more often than by chance.
    assert np.nanmean(within) > np.nanmean(chance) + 0.05


def test_units_have_phases_in_order(corpus):
    seen = Counter()
    for _, _, labels in corpus_files(corpus):
        for unit in labels["units"]:
            if unit["family"] == "still":
                continue
            names = [p[0] for p in unit["phases"]]
            seen.update(names)
            assert "stroke" in names and "hold" in names
            times = [t for p in unit["phases"] for t in p[1:]]
            assert times == sorted(times)
            assert unit["start_s"] <= unit["apex_s"][0] <= unit["end_s"]
    assert seen["preparation"] > 0 and seen["retraction"] > 0


def test_one_utterance_admits_every_family(jfk_features):
    families = Counter()
    sequences = set()
    for seed in range(40):
        motion = gestures.generate(jfk_features, np.random.default_rng(seed))
        families.update(u.family for u in motion.units)
        sequences.add(tuple(u.family for u in motion.units))
    assert set(families) == set(gestures.FAMILIES[1:])
    assert len(sequences) > 30
    gestured = {f: n for f, n in families.items() if f != "still"}
    share = {f: n / sum(gestured.values()) for f, n in gestured.items()}
    total_p = sum(p for f, p in gestures.FAMILY_PROBABILITIES.items() if f != "still")
    for family, n_share in share.items():
        expected = gestures.FAMILY_PROBABILITIES[family] / total_p
        assert abs(n_share - expected) < 0.5 * expected + 0.03, (family, share)


def test_families_move_the_body_parts_they_claim(jfk_features):
    """Nods move the head and not the hands; beats move a hand; lean moves the torso."""
    moved = {}
    for seed in range(30):
        motion = gestures.generate(jfk_features, np.random.default_rng(seed))
        labels = motion.frame_labels()
        for fam in ("nod", "beat", "lean"):
            mask = labels == gestures.FAMILIES.index(fam)
            if mask.any():
                rng_of = {
                    part: np.ptp(
                        motion.params[mask][:, [poses.PARAM_INDEX[p] for p in names]], 0
                    ).max()
                    for part, names in (
                        ("head", ("head_pitch",)),
                        ("arms", ("L_elbow", "R_elbow")),
                        ("torso", ("spine_lean",)),
                    )
                }
                moved.setdefault(fam, []).append(rng_of)
    assert np.median([m["head"] for m in moved["nod"]]) > 5
    assert np.median([m["arms"] for m in moved["beat"]]) > 10
    assert np.median([m["torso"] for m in moved["lean"]]) > 3


def test_rest_pose_at_the_end_after_silence(corpus):
    rest = poses.params_to_rotvecs(poses.rest_params())[0]
    for motion, _, labels in corpus_files(corpus):
        last_end = max([u["end_s"] for u in labels["units"]] + [0.0])
        if labels["frames"] / 20 - last_end > 0.3:
            angle = rotations.geodesic_angle_rad(
                rotations.rotvec_to_quat(motion[-1]), rotations.rotvec_to_quat(rest)
            )
            assert np.degrees(angle).max() < 6.0


def test_any_frame_rate_resamples_to_the_20_fps_take(jfk_features):
    at_20 = gestures.generate(jfk_features, np.random.default_rng(1), fps=20)
    at_60 = gestures.generate(jfk_features, np.random.default_rng(1), fps=60)
    back = resample.resample_rotvecs(at_60.rotvecs, 60, 20)
    n = min(len(back), len(at_20.rotvecs))
    angle = rotations.geodesic_angle_rad(
        rotations.rotvec_to_quat(back[:n]), rotations.rotvec_to_quat(at_20.rotvecs[:n])
    )
    assert np.degrees(angle).max() < 0.5
