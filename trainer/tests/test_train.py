"""Training end to end on a tiny synthetic corpus: losses move, checkpoints resume bit for bit,
the baseline trains, and a trained checkpoint exports to the weights contract."""

import json

import numpy as np
import pytest
import torch
from _training_data import build_tiny_dataset, tiny_config
from safetensors.torch import load_file

from gesticulate_trainer.checkpoint import generator_from_checkpoint, load_checkpoint
from gesticulate_trainer.cli import main
from gesticulate_trainer.config import load_config
from gesticulate_trainer.dataset import load_stats
from gesticulate_trainer.export import load_exported
from gesticulate_trainer.synthesis import synthesize
from gesticulate_trainer.train import Trainer, TrainError, train


@pytest.fixture(scope="module", autouse=True)
def _threads():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return build_tiny_dataset(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="module")
def wgan_run(dataset, tmp_path_factory):
    run = tmp_path_factory.mktemp("wgan")
    summary = train(tiny_config(dataset), run, progress=False)
    return run, summary


def _records(run, kind):
    lines = (run / "log.jsonl").read_text().splitlines()
    return [r for r in map(json.loads, lines) if r["kind"] == kind]


def test_tiny_wgan_trains_and_its_losses_move(wgan_run, dataset):
    run, summary = wgan_run
    assert summary["step"] == 40
    train_log = _records(run, "train")
    assert [r["step"] for r in train_log] == list(range(5, 41, 5))
    first = train_log[0]
    for key in ("loss_critic", "wasserstein", "gradient_penalty", "adversarial", "continuity"):
        assert np.isfinite([r[key] for r in train_log]).all(), key

    def late(key: str) -> float:
        """Median over the second half of the run: a single logged mean of 5 steps is noisy
        (and its rounding differs between CPUs), the trend is not."""
        return float(np.median([r[key] for r in train_log[len(train_log) // 2 :]]))

    # The critic meets its gradient-penalty constraint (the penalty starts near 1 for a
    # random critic) and its loss falls with it.
    assert late("gradient_penalty") < 0.5 * first["gradient_penalty"]
    assert late("loss_critic") < 0.5 * first["loss_critic"]
    # The generator learns to continue its seed.
    assert late("continuity") < 0.85 * first["continuity"]
    dev = _records(run, "dev")
    assert [r["step"] for r in dev] == [20, 40]
    assert all(np.isfinite(r["dev_kde_rotations"]) for r in dev)
    best = load_checkpoint(run / "best.pt")
    assert best["best"]["value"] == max(r["dev_kde_rotations"] for r in dev)
    assert best["step"] == best["best"]["step"]
    assert (run / "last.pt").is_file()
    assert any((run / "tensorboard").iterdir())
    # The resolved configuration is saved and reads back to the same values.
    assert load_config(run / "config.toml") == tiny_config(dataset)


def _assert_same_state(a, b, where=""):
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_same_state(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same_state(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_resume_continues_bit_for_bit(dataset, tmp_path):
    overrides = ("train.steps=12", "train.checkpoint_every=6", "train.eval_every=4")
    straight = tmp_path / "straight"
    train(tiny_config(dataset, *overrides), straight, progress=False)
    halves = tmp_path / "halves"
    train(tiny_config(dataset, *overrides, "train.steps=6"), halves, progress=False)
    assert (
        main(["train", "--run-dir", str(halves), "--resume", "--set", "train.steps=12", "--quiet"])
        == 0
    )
    a, b = load_checkpoint(straight / "last.pt"), load_checkpoint(halves / "last.pt")
    assert a["step"] == b["step"] == 12
    for key in ("generator", "critic", "opt_generator", "opt_critic", "rng"):
        _assert_same_state(a[key], b[key], key)
    # Not trivially equal: training changed the weights.
    init = Trainer(tiny_config(dataset), tmp_path / "init", progress=False).generator.state_dict()
    assert not torch.equal(init["gru1.weight_ih_l0"], a["generator"]["gru1.weight_ih_l0"])


def test_batch_alpha_variant_and_baseline_train(dataset, tmp_path):
    run = tmp_path / "alpha"
    train(tiny_config(dataset, "train.steps=3", "train.gp_alpha=batch"), run, progress=False)
    (record,) = _records(run, "train")  # logged at the last step
    assert record["step"] == 3 and np.isfinite(record["gradient_penalty"])

    base = tmp_path / "l1"
    train(tiny_config(dataset, "train.objective=l1", "train.steps=30"), base, progress=False)
    log = _records(base, "train")
    assert log[-1]["l1"] < 0.9 * log[0]["l1"]
    state = load_checkpoint(base / "last.pt")
    assert state["critic"] is None and state["opt_critic"] is None
    # The baseline is deterministic: z = 0, whatever the noise generator says.
    model = generator_from_checkpoint(state)
    audio = [np.random.default_rng(0).normal(size=(80, 3)).astype(np.float32)]
    a = synthesize(model, audio, torch.Generator().manual_seed(1), zero_noise=True)[0]
    b = synthesize(model, audio, torch.Generator().manual_seed(2), zero_noise=True)[0]
    np.testing.assert_array_equal(a, b)


def test_trained_checkpoint_exports_to_the_weights_contract(wgan_run, dataset, tmp_path):
    run, _ = wgan_run
    out = tmp_path / "export"
    # --resume at the final step trains nothing and exports best.pt.
    rc = main(
        ["train", "--run-dir", str(run), "--resume", "--quiet", "--export", str(out), "--name", "m"]
    )
    assert rc == 0
    manifest = json.loads((out / "m.json").read_text())
    state = load_checkpoint(run / "best.pt")
    assert manifest["provenance"]["kind"] == "trained"
    assert manifest["provenance"]["steps"] == state["step"]
    assert manifest["provenance"]["corpus"].startswith("synthetic corpus (")
    assert "seed 3" in manifest["provenance"]["corpus"]
    stats = load_stats(dataset)
    np.testing.assert_allclose(manifest["audio"]["mean"], stats.audio_mean, rtol=1e-6)
    np.testing.assert_allclose(manifest["motion"]["std"], stats.motion_std, rtol=1e-6)
    assert manifest["architecture"]["gru_hidden"] == 16

    reloaded, _ = load_exported(out / "m.json")
    original = generator_from_checkpoint(state)
    for name, tensor in original.state_dict().items():
        assert torch.equal(tensor, reloaded.state_dict()[name]), name
    golden = load_file(str(out / "m.golden.safetensors"))
    with torch.no_grad():
        expected = original(golden["audio"], golden["z"], golden["seed"])
    torch.testing.assert_close(golden["output"], expected, rtol=0, atol=1e-6)


def test_bad_input_gives_a_message_not_a_traceback(tmp_path, capsys):
    assert main(["train", "--run-dir", str(tmp_path / "r"), "--dataset", str(tmp_path)]) == 1
    assert f"{tmp_path}/stats.json: missing" in capsys.readouterr().err
    assert main(["train", "--run-dir", str(tmp_path / "r"), "--set", "train.nope=1"]) == 1
    assert "unknown key 'train.nope'" in capsys.readouterr().err
    assert main(["train", "--run-dir", str(tmp_path / "r"), "--resume"]) == 1
    assert "last.pt: no such checkpoint" in capsys.readouterr().err


def test_time_limit_stops_resumably(dataset, tmp_path):
    run = tmp_path / "timed"
    # 3 ms: the limit is reached after the first step.
    summary = train(tiny_config(dataset, "train.max_minutes=0.00005"), run, progress=False)
    assert 1 <= summary["step"] < 40
    state = load_checkpoint(run / "last.pt")
    assert state["step"] == summary["step"] and state["elapsed_s"] > 0.003
    # Stopped between evaluations, it still evaluates the step it stopped at.
    assert _records(run, "dev")[-1]["step"] == summary["step"]
    # Resumed with the same limit, it has no time left and trains nothing.
    assert main(["train", "--run-dir", str(run), "--resume", "--quiet"]) == 0
    assert load_checkpoint(run / "last.pt")["step"] == summary["step"]
    rc = main(
        ["train", "--run-dir", str(run), "--resume", "--quiet", "--set", "train.max_minutes=0"]
    )
    assert rc == 0 and load_checkpoint(run / "last.pt")["step"] == 40


def test_two_feature_variant_trains_and_exports(dataset, tmp_path):
    run = tmp_path / "f2"
    cfg = tiny_config(dataset, 'data.features=["power_db", "f0_semitone"]', "train.steps=4")
    train(cfg, run, progress=False)
    out = tmp_path / "export"
    rc = main(["train", "--run-dir", str(run), "--resume", "--quiet", "--export", str(out)])
    assert rc == 0
    manifest = json.loads((out / "default.json").read_text())
    assert manifest["audio"]["feature_names"] == ["power_db", "f0_semitone"]
    stats = load_stats(dataset)
    np.testing.assert_allclose(manifest["audio"]["std"], stats.audio_std[:2], rtol=1e-6)
    assert manifest["architecture"]["audio_dim"] == 2


def test_a_run_can_start_from_an_export(wgan_run, dataset, tmp_path):
    """train.init_generator: a new run's generator starts with the export's weights (then
    trains on); an export of another architecture is refused, naming the file."""
    run, _ = wgan_run
    out = tmp_path / "export"
    rc = main(["train", "--run-dir", str(run), "--resume", "--quiet", "--export", str(out)])
    assert rc == 0
    exported, _ = load_exported(out / "default.json")
    config = tiny_config(dataset, f'train.init_generator="{out / "default.json"}"')
    trainer = Trainer(config, tmp_path / "fine-tune", progress=False)
    for name, tensor in exported.state_dict().items():
        assert torch.equal(trainer.generator.state_dict()[name], tensor), name
    wider = tiny_config(
        dataset, f'train.init_generator="{out / "default.json"}"', "model.gru_hidden=24"
    )
    with pytest.raises(TrainError, match="default.json has architecture"):
        Trainer(wider, tmp_path / "wider", progress=False)
    missing = tiny_config(dataset, f'train.init_generator="{tmp_path / "none.json"}"')
    with pytest.raises(TrainError, match="cannot read"):
        Trainer(missing, tmp_path / "missing", progress=False)
