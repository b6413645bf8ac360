"""Evaluation: chunked synthesis, mode-coverage metrics and the report of trained checkpoints."""

import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from _training_data import build_tiny_dataset, tiny_config

from gesticulate_trainer import evaluate
from gesticulate_trainer.cli import main
from gesticulate_trainer.commands.train import evaluation_summary
from gesticulate_trainer.config import Config
from gesticulate_trainer.dataset import Split
from gesticulate_trainer.export import TINY_CONFIG
from gesticulate_trainer.model import Generator
from gesticulate_trainer.synthesis import chunk_count, overlap_weights, synthesize
from gesticulate_trainer.train import train

pytestmark = pytest.mark.usefixtures("one_thread")


def chunks_by_hand(
    model: Generator, audio: np.ndarray, noise: torch.Generator, hop: int, count: int
) -> list[np.ndarray]:
    """The chunks synthesis chains, one by one: chunk k sees audio[hop k : hop k + 34] (the
    last frame repeated past the end), noise drawn in order, and chunk k - 1's frames
    hop .. hop + 4 as its seed (zero for chunk 0)."""
    z = torch.randn(count, 20, generator=noise)
    padding = max(0, (count - 1) * hop + 34 - len(audio))
    padded = np.concatenate([audio, np.repeat(audio[-1:], padding, axis=0)])
    seed = torch.zeros(1, 34, 36)
    chunks = []
    with torch.no_grad():
        for k in range(count):
            a = torch.from_numpy(padded[None, hop * k : hop * k + 34])
            chunks.append(model(a, z[k : k + 1], seed)[0].numpy())
            seed = torch.zeros(1, 34, 36)
            seed[0, :4] = torch.from_numpy(chunks[-1][hop : hop + 4])
    return chunks


def test_synthesis_chains_chunks_and_crossfades_the_overlap():
    torch.manual_seed(0)
    model = Generator(TINY_CONFIG).eval()
    audio = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
    (out,) = synthesize(model, [audio], torch.Generator().manual_seed(3))
    assert out.shape == (100, 36)
    assert chunk_count(100, 34, 4) == 4  # 4 + 4 * 30 >= 100 frames
    # Redo it by hand: chunk k sees audio[30k : 30k + 34] and the last 4 frames of chunk k - 1.
    chunks = chunks_by_hand(model, audio, torch.Generator().manual_seed(3), hop=30, count=4)
    w = overlap_weights(4)[:, None]
    np.testing.assert_allclose(w[:, 0], [0.8, 0.6, 0.4, 0.2])
    np.testing.assert_allclose(out[:30], chunks[0][:30], atol=1e-6)
    np.testing.assert_allclose(out[30:34], w * chunks[0][30:] + (1 - w) * chunks[1][:4], atol=1e-6)
    np.testing.assert_allclose(out[34:60], chunks[1][4:30], atol=1e-6)
    np.testing.assert_allclose(out[94:100], chunks[3][4:10], atol=1e-6)
    # Batched with a shorter sequence, the longer one's output does not change.
    out2 = synthesize(model, [audio, audio[:40]], torch.Generator().manual_seed(3))
    np.testing.assert_allclose(out2[0], out, atol=1e-6)


def test_a_seed_overlap_model_shows_the_previous_chunk_over_the_overlap():
    torch.manual_seed(0)
    model = Generator(replace(TINY_CONFIG, overlap="seed")).eval()
    audio = np.random.default_rng(0).normal(size=(70, 3)).astype(np.float32)
    (out,) = synthesize(model, [audio], torch.Generator().manual_seed(3))
    g = torch.Generator().manual_seed(3)
    z = torch.randn(3, 20, generator=g)
    with torch.no_grad():
        first = model(torch.from_numpy(audio[None, :34]), z[:1], torch.zeros(1, 34, 36))[0]
        seed = torch.zeros(1, 34, 36)
        seed[0, :4] = first[-4:]
        second = model(torch.from_numpy(audio[None, 30:64]), z[1:2], seed)[0]
    np.testing.assert_array_equal(out[:4], np.repeat(first[4:5].numpy(), 4, axis=0))
    np.testing.assert_array_equal(out[4:34], first[4:].numpy())
    np.testing.assert_allclose(out[34:64], second[4:].numpy(), atol=1e-6)
    np.testing.assert_array_equal(overlap_weights(4, "seed"), np.ones(4))


def test_a_short_hop_seeds_from_where_the_next_chunk_starts_and_shows_it_from_there():
    torch.manual_seed(0)
    model = Generator(replace(TINY_CONFIG, overlap="seed", hop_frames=22)).eval()
    audio = np.random.default_rng(0).normal(size=(70, 3)).astype(np.float32)
    (out,) = synthesize(model, [audio], torch.Generator().manual_seed(3))
    assert chunk_count(70, 34, 4, 22) == 3  # chunks at 0, 22 and 44 reach frame 78 >= 70
    # Redo it by hand: chunk k sees audio[22k : 22k + 34], its seed is chunk k - 1's frames
    # 22 .. 26, and it is shown from its frame 4 on until chunk k + 1 takes over.
    chunks = chunks_by_hand(model, audio, torch.Generator().manual_seed(3), hop=22, count=3)
    np.testing.assert_array_equal(out[:4], np.repeat(chunks[0][4:5], 4, axis=0))
    np.testing.assert_allclose(out[4:26], chunks[0][4:26], atol=1e-6)
    np.testing.assert_allclose(out[26:48], chunks[1][4:26], atol=1e-6)
    np.testing.assert_allclose(out[48:70], chunks[2][4:26], atol=1e-6)


def test_mode_coverage_metrics_on_known_motion():
    speeds = [np.array([1.0, 2.0, 10.0, 20.0]), np.array([0.0, 50.0])]
    masks = [np.array([True, True, True, False]), np.array([True, True])]
    assert evaluate.still_fraction(speeds, masks) == pytest.approx(3 / 5)
    h = evaluate.speed_histogram(speeds)
    assert h.sum() == pytest.approx(1.0)
    assert evaluate.total_variation(h, h) == 0.0
    other = evaluate.speed_histogram([np.full(10, 250.0)])
    assert evaluate.total_variation(h, other) == pytest.approx(1.0)
    still = np.zeros((20, 36))
    moved = still.copy()
    moved[:, 3 * 5 + 2] = 0.5  # LeftArm turns: the left hand tip moves
    assert evaluate.diversity_across_seeds([[still], [still]]) == 0.0
    assert evaluate.diversity_across_seeds([[still], [moved]]) > 5.0


def speech_features(frames: int = 240, seed: int = 0) -> np.ndarray:
    """(frames, 3) model features of two stretches of speech with prosodic peaks."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 20.0
    speech = ((t > 1.0) & (t < 4.5)) | ((t > 6.0) & (t < 10.0))
    wiggle = 8.0 * np.sin(2 * np.pi * 1.7 * t) + rng.normal(0, 1, frames)
    power = np.where(speech, -25.0 + wiggle, -70.0)
    f0 = np.where(speech, 48.0 + 4.0 * np.sin(2 * np.pi * 0.9 * t), 0.0)
    return np.stack([power, f0, speech.astype(np.float64)], axis=1).astype(np.float32)


def labelled_split(files: int = 2) -> Split:
    audio = [speech_features(240 + 20 * i, seed=i) for i in range(files)]
    offsets = np.cumsum([0] + [len(a) for a in audio])
    frames = int(offsets[-1])
    return Split(
        audio=np.concatenate(audio),
        motion=np.zeros((frames, 36), dtype=np.float32),
        labels=np.zeros(frames, dtype=np.int16),
        offsets=offsets,
        file_ids=tuple(f"{i:05d}" for i in range(files)),
    )


def test_reference_is_the_corpus_generator_deterministic_per_seed_and_different_across_seeds():
    split = labelled_split()
    a = evaluate.reference_generations(split, 3, seed=11)
    b = evaluate.reference_generations(split, 3, seed=11)
    c = evaluate.reference_generations(split, 1, seed=12)
    assert len(a) == 3 and [len(m) for m in a[0]] == [240, 260]
    for ga, gb in zip(a, b, strict=True):
        for x, y in zip(ga, gb, strict=True):
            assert x.shape == (len(x), 36) and np.array_equal(x, y)
    # Generations differ from each other and from another seed's, file by file.
    for i in range(2):
        assert np.abs(a[0][i] - a[1][i]).max() > 0.01
        assert np.abs(a[0][i] - c[0][i]).max() > 0.01
    # It is the corpus' gesture generator: file i of generation g is generate() with
    # default_rng([seed, g, i]) on that file's features.
    from gesticulate_trainer.synth import gestures

    direct = gestures.generate(
        split.file(1)[0].astype(np.float64), np.random.default_rng([11, 2, 1]), frames=260
    )
    np.testing.assert_array_equal(a[2][1], direct.rotvecs.reshape(260, 36).astype(np.float32))
    # The corpus holds the shoulder x/y and hand x/z rotations at exactly 0.
    pooled = np.concatenate(a[0])
    assert np.all(pooled[:, [12, 13, 21, 23, 24, 25, 33, 35]] == 0.0)


def test_fair_reference_scores_every_model_at_its_own_fixed_bandwidths():
    split = labelled_split()
    reference = evaluate.reference_generations(split, 2, seed=5)
    split = Split(
        split.audio, np.concatenate(reference[1]), split.labels, split.offsets, split.file_ids
    )
    config = Config()
    constant = [12, 13, 21, 23, 24, 25, 33, 35]
    fair = evaluate.FairReference.build(split, constant, config, generations=2)
    assert fair.source == "resampled corpus generator" and len(fair.live) == 28
    assert fair.truth["rotations"].shape[1] == 28
    # The truth is generation 1 itself, so it scores higher than generation 0 or a still body.
    own = fair.score(evaluate.reference_generations(split, 2, seed=5)[1], config)
    other = fair.score(fair.generations[0], config)
    still = fair.score([np.zeros_like(m) for m in fair.generations[0]], config)
    for s in evaluate.SPACES:
        assert own[s] > other[s] > still[s]
    # Without the corpus generator the bandwidths come from the ground truth itself.
    config.eval.reference = "ground_truth"
    plain = evaluate.FairReference.build(split, constant, config)
    assert plain.source == "ground truth" and plain.generations == []


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    dataset = build_tiny_dataset(root)
    wgan, base = root / "wgan", root / "l1"
    train(tiny_config(dataset, "train.steps=20", "train.eval_every=20"), wgan, progress=False)
    cfg = tiny_config(dataset, "train.objective=l1", "train.steps=20", "train.eval_every=20")
    train(cfg, base, progress=False)
    return dataset, wgan, base


def test_eval_reports_wgan_and_baseline_side_by_side(runs, capsys):
    dataset, wgan, base = runs
    out = wgan / "report"
    args = ["eval", str(wgan / "last.pt"), str(base / "last.pt"), "--out", str(out)]
    assert main([*args, "--labels", "WGAN,L1", "--set", "eval.generations=2"]) == 0
    results = json.loads((out / "results.json").read_text())
    for name in ("report.md", "fig4_speed_histogram.png", "fig5_speed_over_time.png"):
        assert (out / name).stat().st_size > 0, name
    gt = results["ground_truth"]
    assert 0.0 < gt["still_voiced"] < 1.0
    assert gt["diversity_cm"] > 0  # two takes of each utterance, different gestures
    for space in evaluate.SPACES:
        # The self-fit includes each frame's own kernel, leave-one-out does not.
        assert gt["kde_self"][space]["mean"] > gt["kde_leave_one_out"][space]["mean"]
    assert set(gt["kde_train_split"]) == set(evaluate.SPACES)
    # The synthetic corpus is labelled, so gesture classes are compared too.
    assert sum(gt["gesture_classes"].values()) == pytest.approx(1.0)
    assert 0.0 <= results["models"]["WGAN"]["gesture_class_tv"]["mean"] <= 1.0
    w, b = results["models"]["WGAN"], results["models"]["L1"]
    assert len(w["kde"]["rotations"]["values"]) == 2
    assert all(np.isfinite(w["kde"][s]["mean"]) for s in evaluate.SPACES)
    assert b["diversity_cm"] == 0.0 and w["diversity_cm"] > 0.0  # z = 0 vs noise
    assert b["kde"]["rotations"]["values"][0] == b["kde"]["rotations"]["values"][1]
    # The fair protocol: the re-sampled reference, one bandwidth per space for every model.
    fair = results["fair"]
    assert fair["source"] == "resampled corpus generator"
    assert len(fair["live_rotation_dims"]) == 36 - 8
    ref = fair["reference"]
    assert len(ref["kde_fixed"]["rotations"]["values"]) == 2
    for s in evaluate.SPACES:
        assert fair["bandwidths"][s] > 0
        assert w["gap_fixed"][s] == pytest.approx(
            ref["kde_fixed"][s]["mean"] - w["kde_fixed"][s]["mean"]
        )
        # The tiny, barely trained models are far from the data process.
        assert ref["kde_fixed"][s]["mean"] > w["kde_fixed"][s]["mean"]
        # The gesture families' shares of the gap add up to it.
        shares = {k: v for k, v in w["gap_by_family"][s].items() if k != "top_decile_share"}
        assert sum(shares.values()) == pytest.approx(w["gap_fixed"][s], rel=1e-6, abs=1e-9)
        assert 0.0 < w["gap_by_family"][s]["top_decile_share"] <= 1.0
    assert 0.0 < ref["still_voiced"]["mean"] < 1.0 and ref["still_silence"]["mean"] > 0.8
    assert 0.0 <= ref["speed_hist_tv"]["mean"] < w["speed_hist_tv"]["mean"]
    # What a manifest keeps of it: the fixed-bandwidth gaps and the coverage measures too.
    summary = evaluation_summary(results)
    assert summary["reference"]["still_silence"] == round(ref["still_silence"]["mean"], 4)
    kept = summary["models"]["WGAN"]
    assert kept["gap_fixed"]["velocities"] == round(w["gap_fixed"]["velocities"], 3)
    assert kept["still_silence"][0] == round(w["still_silence"]["mean"], 4)
    assert set(kept) >= {"kde", "median_speed_voiced_cm_s", "gesture_class_tv", "speed_hist_tv"}
    report = (out / "report.md").read_text()
    assert "| WGAN |" in report and "| L1 |" in report and "still while voiced" in report
    assert "re-sampled corpus generator (reference)" in report and "rotations fixed" in report
    assert "gap to WGAN" in report and "ground truth of the train split" in report
    assert "Where the fixed-bandwidth gap lies" in report and "| WGAN, velocities |" in report


def test_gap_by_family_splits_a_known_deficit_by_label():
    labels = np.array([0, 0, 2, 2, 2, 4, 4, 4, 4, -1])
    ref = np.zeros(10)
    model = np.array([0.0, 0.0, -1.0, -1.0, -6.0, -2.0, 0.0, 0.0, 0.0, 0.0])
    spaces = {s: ref for s in evaluate.SPACES}, {s: model for s in evaluate.SPACES}
    out = evaluate.gap_by_family(*spaces, {s: labels for s in evaluate.SPACES})
    for s in evaluate.SPACES:
        # Total deficit 10 over 10 frames: beat holds 8 of it, deictic 2, rest and unknown 0.
        assert out[s] == pytest.approx(
            {"rest": 0.0, "beat": 0.8, "deictic": 0.2, "unknown": 0.0, "top_decile_share": 0.6}
        )


def test_eval_errors_are_messages(tmp_path, capsys):
    assert main(["eval", str(tmp_path / "none.pt")]) == 1
    assert "none.pt: no such checkpoint" in capsys.readouterr().err
    bogus = tmp_path / "bogus.pt"
    torch.save({"hello": 1}, bogus)
    assert main(["eval", str(bogus)]) == 1
    assert "not a gesticulate training checkpoint" in capsys.readouterr().err
