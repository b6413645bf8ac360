"""Evaluation: chunked synthesis, mode-coverage metrics and the report of trained checkpoints."""

import json

import numpy as np
import pytest
import torch
from _training_data import build_tiny_dataset, tiny_config

from gesticulate_trainer import evaluate
from gesticulate_trainer.cli import main
from gesticulate_trainer.export import TINY_CONFIG
from gesticulate_trainer.model import Generator
from gesticulate_trainer.synthesis import chunk_count, crossfade_weights, synthesize
from gesticulate_trainer.train import train


@pytest.fixture(scope="module", autouse=True)
def _threads():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_synthesis_chains_chunks_and_crossfades_the_overlap():
    torch.manual_seed(0)
    model = Generator(TINY_CONFIG).eval()
    audio = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
    (out,) = synthesize(model, [audio], torch.Generator().manual_seed(3))
    assert out.shape == (100, 36)
    assert chunk_count(100, 34, 4) == 4  # 4 + 4 * 30 >= 100 frames
    # Redo it by hand: chunk k sees audio[30k : 30k + 34] and the last 4 frames of chunk k - 1.
    g = torch.Generator().manual_seed(3)
    z = torch.randn(4, 20, generator=g)
    padded = np.concatenate([audio, np.repeat(audio[-1:], 24, axis=0)])
    seed = torch.zeros(1, 34, 36)
    chunks = []
    with torch.no_grad():
        for k in range(4):
            a = torch.from_numpy(padded[None, 30 * k : 30 * k + 34])
            chunks.append(model(a, z[k : k + 1], seed)[0].numpy())
            seed = torch.zeros(1, 34, 36)
            seed[0, :4] = torch.from_numpy(chunks[-1][-4:])
    w = crossfade_weights(4)[:, None]
    np.testing.assert_allclose(w[:, 0], [0.8, 0.6, 0.4, 0.2])
    np.testing.assert_allclose(out[:30], chunks[0][:30], atol=1e-6)
    np.testing.assert_allclose(out[30:34], w * chunks[0][30:] + (1 - w) * chunks[1][:4], atol=1e-6)
    np.testing.assert_allclose(out[34:60], chunks[1][4:30], atol=1e-6)
    np.testing.assert_allclose(out[94:100], chunks[3][4:10], atol=1e-6)
    # Batched with a shorter sequence, the longer one's output does not change.
    out2 = synthesize(model, [audio, audio[:40]], torch.Generator().manual_seed(3))
    np.testing.assert_allclose(out2[0], out, atol=1e-6)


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
    report = (out / "report.md").read_text()
    assert "| WGAN |" in report and "| L1 |" in report and "still while voiced" in report
    assert "gap GT on itself - WGAN" in report and "ground truth of the train split" in report


def test_eval_errors_are_messages(tmp_path, capsys):
    assert main(["eval", str(tmp_path / "none.pt")]) == 1
    assert "none.pt: no such checkpoint" in capsys.readouterr().err
    bogus = tmp_path / "bogus.pt"
    torch.save({"hello": 1}, bogus)
    assert main(["eval", str(bogus)]) == 1
    assert "not a gesticulate training checkpoint" in capsys.readouterr().err
