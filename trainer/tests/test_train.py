"""Training end to end on a tiny synthetic corpus: losses move, checkpoints resume bit for bit,
the baseline trains, and a trained checkpoint exports to the weights contract."""

import json

import numpy as np
import pytest
import torch
from _training_data import build_tiny_dataset, tiny_config
from safetensors.torch import load_file

from gesticulate_trainer import losses, skeleton
from gesticulate_trainer.checkpoint import (
    checkpoint_config,
    generator_from_checkpoint,
    load_checkpoint,
)
from gesticulate_trainer.cli import main
from gesticulate_trainer.config import load_config
from gesticulate_trainer.dataset import Split, load_split, load_stats
from gesticulate_trainer.evaluate import generate_split, model_from_checkpoint
from gesticulate_trainer.export import load_exported
from gesticulate_trainer.synth.prosody import POWER_COL, VOICED_COL
from gesticulate_trainer.synthesis import synthesize
from gesticulate_trainer.train import SpeedFrames, Trainer, TrainError, rest_mask, train

pytestmark = pytest.mark.usefixtures("one_thread")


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
    # best.pt is picked by the fixed-bandwidth measure (the three spaces summed).
    for r in dev:
        parts = [r[f"dev_fair_{s}"] for s in ("rotations", "positions", "velocities")]
        assert r["dev_fair_sum"] == pytest.approx(sum(parts))
    best = load_checkpoint(run / "best.pt")
    assert best["best"]["metric"] == "dev_fair_sum"
    assert best["best"]["value"] == max(r["dev_fair_sum"] for r in dev)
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
    # The baseline is deterministic the way `eval` runs it: the same motion for any noise seed.
    split = load_split(dataset, "dev")
    model = model_from_checkpoint(state, checkpoint_config(state), "l1")
    a = generate_split(model, split, seed=1, files=1)[0]
    b = generate_split(model, split, seed=2, files=1)[0]
    np.testing.assert_array_equal(a, b)


def test_the_wgan_samples_another_motion_per_seed_the_way_eval_runs_it(wgan_run, dataset):
    run, _ = wgan_run
    state = load_checkpoint(run / "best.pt")
    model = model_from_checkpoint(state, checkpoint_config(state), "wgan")
    split = load_split(dataset, "dev")
    a = generate_split(model, split, seed=1, files=1)[0]
    b = generate_split(model, split, seed=2, files=1)[0]
    assert np.abs(a - b).max() > 1e-4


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


def test_constant_dims_stay_exactly_constant_through_train_export_and_the_rust_generators(
    wgan_run, dataset, tmp_path
):
    """The dataset marks the dims the corpus never moves; the trained generator outputs 0 there
    in normalised units, the f16 export's golden outputs and a synthesis de-normalise to exactly
    the manifest mean, and so do the Rust generators reading the export."""
    stats = load_stats(dataset)
    assert stats.motion_constant == (12, 13, 21, 23, 24, 25, 33, 35)
    run, _ = wgan_run
    state = load_checkpoint(run / "last.pt")
    assert state["stats"]["motion_constant"] == list(stats.motion_constant)
    assert generator_from_checkpoint(state).constant_dims == stats.motion_constant
    out = tmp_path / "export"
    rc = main(
        ["train", "--run-dir", str(run), "--resume", "--quiet", "--export", str(out)]
        + ["--name", "m", "--dtype", "f16"]
    )
    assert rc == 0
    dims = list(stats.motion_constant)
    weights = load_file(str(out / "m.safetensors"))
    assert "live_mask" not in weights  # the Rust loader refuses extra tensors
    assert torch.all(weights["out_net.2.weight"][dims] == 0)
    assert torch.all(weights["out_net.2.bias"][dims] == 0)
    live = [d for d in range(36) if d not in dims]
    assert torch.all(weights["out_net.2.bias"][live] != 0)
    golden = load_file(str(out / "m.golden.safetensors"))
    assert torch.all(golden["output"][..., dims] == 0)
    assert golden["output"][..., live].abs().min() > 0
    exported, manifest = load_exported(out / "m.json")
    mean = np.asarray(manifest["motion"]["mean"], dtype=np.float32)
    std = np.asarray(manifest["motion"]["std"], dtype=np.float32)
    audio = [np.random.default_rng(0).normal(size=(200, 3)).astype(np.float32)]
    motion = synthesize(exported, audio, torch.Generator().manual_seed(0))[0] * std + mean
    assert np.array_equal(motion[:, dims], np.broadcast_to(mean[dims], (200, len(dims))))
    assert motion[:, live].std(axis=0).min() > 0
    # The Rust generators (fast CPU and reference) on a WAV of the corpus.
    from gesticulate_trainer.features import FeatureExtractionError, find_gesticulate_binary

    try:
        binary = find_gesticulate_binary()
    except FeatureExtractionError as error:
        pytest.skip(f"Rust part: {error}")
    import subprocess

    wav = sorted((dataset.parent / "corpus").glob("audio*.wav"))[0]
    for flag in ("--cpu", "--reference"):
        csv = tmp_path / f"rust{flag}.csv"
        subprocess.run(
            [str(binary), "synth", str(wav), "--model", str(out / "m.json"), flag]
            + ["--cutoff-hz", "0", "--seed", "3", "--out", str(csv)],
            check=True,
            capture_output=True,
        )
        rows = np.loadtxt(csv, delimiter=",", skiprows=1)
        rot = rows[:, -36:]
        assert len(rot) > 20
        assert np.all(rot[:, dims] == rot[0, dims]), flag  # exactly constant over time
        np.testing.assert_allclose(rot[0, dims], mean[dims], atol=1e-12)
        assert rot[:, live].std(axis=0).min() > 0, flag


def _modes_during_step(trainer):
    seen = []
    handle = trainer.generator.register_forward_pre_hook(lambda m, _: seen.append(m.training))
    trainer.train_step()
    handle.remove()
    return seen


def test_fakes_come_from_the_generator_in_the_configured_mode(dataset, tmp_path):
    """train.fake_mode: "eval" (default) makes every fake, critic's and generator step's, with
    dropout off, as the exported model runs; "train" with dropout on; the baseline trains in
    train mode. model.dropout is the rate the generator's train mode uses."""
    for mode, objective, expected in (
        ("eval", "wgan", False),
        ("train", "wgan", True),
        ("eval", "l1", True),
    ):
        config = tiny_config(
            dataset,
            f"train.fake_mode={mode}",
            f"train.objective={objective}",
            "model.dropout=0.35",
        )
        trainer = Trainer(config, tmp_path / f"{mode}-{objective}", progress=False)
        assert trainer.generator.dropout.p == 0.35
        seen = _modes_during_step(trainer)
        assert seen == [expected] * (config.train.n_critic + 1 if objective == "wgan" else 1)


def test_a_seed_overlap_run_judges_fakes_with_the_seed_in_their_seed_frames(dataset, tmp_path):
    """model.overlap = "seed": synthesis shows the previous chunk over the overlap, so the
    critic judges each fake with its seed frames replaced by its seed (a file start's by its
    first generated frame); with "crossfade" it judges the generator's own frames there."""
    for overlap in ("seed", "crossfade"):
        config = tiny_config(
            dataset, f'model.overlap="{overlap}"', "train.first_chunk_fraction=0.5"
        )
        trainer = Trainer(config, tmp_path / overlap, progress=False)
        n, s = config.train.n_critic, config.model.seed_frames
        _, _, first, seed, _ = trainer._batch(n - 1)  # the generator step's batch
        assert first.any() and (~first).any()
        judged = []
        handle = trainer.critic.register_forward_pre_hook(
            lambda _, args, judged=judged: judged.append(args[1].detach().clone())
        )
        trainer.train_step()
        handle.remove()
        fake = judged[-1]  # the generator's adversarial loss
        same = (fake[:, :s] == seed[:, :s]).flatten(1).all(dim=1)
        held = (fake[:, :s] == fake[:, s : s + 1]).flatten(1).all(dim=1)
        if overlap == "seed":
            # A file start has no seed to show: it holds its first generated frame.
            assert same[~first].all() and held[first].all()
        else:
            assert not same.any() and not held.any()


def test_critic_warmup_runs_extra_critic_updates_before_the_first_generator_step(dataset, tmp_path):
    trainer = Trainer(tiny_config(dataset, "train.critic_warmup=3"), tmp_path, progress=False)
    n = trainer.config.train.n_critic

    def critic_updates():
        return int(next(iter(trainer.opt_c.state.values()))["step"])

    trainer.train_step()
    assert critic_updates() == n + 3
    trainer.train_step()
    assert critic_updates() == 2 * n + 3


def test_self_seeded_windows_are_seeded_with_the_generators_own_previous_chunk(dataset, tmp_path):
    """With train.self_seed_fraction = 1 every window that is not a file start is the last chunk
    of a chunk-plus-hop window, seeded with what the generator made of the chunk before it
    (its last seed frames), as synthesis chains chunks; at 0 the seed is the ground truth."""
    config = tiny_config(dataset, "train.self_seed_fraction=1.0", "train.first_chunk_fraction=0.2")
    trainer = Trainer(config, tmp_path / "self-seed", progress=False)
    trainer.generator.eval()
    m = config.model
    hop, s = m.chunk_frames - m.seed_frames, m.seed_frames
    assert trainer.sampler.chunk_frames == m.chunk_frames + hop
    t = config.train
    per = slice(0, t.batch_size)
    audio_all, motion_all, first, _ = trainer.sampler.batch(
        t.seed, 0, 0, t.batch_size, t.first_chunk_fraction, per
    )
    noise_state = trainer.noise.get_state()
    audio, real, got_first, seed, _ = trainer._batch(0)
    assert torch.equal(got_first, first) and first.any() and (~first).any()
    own = ~first
    assert torch.equal(real[own], motion_all[own, hop:])
    assert torch.equal(audio[own], audio_all[own, hop:])
    assert torch.equal(real[first], motion_all[first, : m.chunk_frames])
    assert torch.all(seed[first] == 0)
    # Replay the generator on the chunk before, with the same noise.
    trainer.noise.set_state(noise_state)
    prev = motion_all[own, : m.chunk_frames]
    prev_seed = torch.zeros_like(prev)
    prev_seed[:, :s] = prev[:, :s]
    with torch.no_grad():
        expected = trainer.generator(
            audio_all[own, : m.chunk_frames], trainer._noise(int(own.sum())), prev_seed
        )[:, hop:]
    torch.testing.assert_close(seed[own, :s], expected)
    assert torch.all(seed[:, s:] == 0)
    assert not torch.allclose(seed[own, :s], real[own, :s]), "seeds are not the ground truth"

    teacher = Trainer(tiny_config(dataset), tmp_path / "teacher", progress=False)
    _, real0, first0, seed0, _ = teacher._batch(0)
    assert torch.equal(seed0[~first0, :s], real0[~first0, :s])


def test_a_run_can_go_on_from_an_exported_generator_and_critic(wgan_run, dataset, tmp_path):
    """`train --export --critic-dir` writes the critic beside the export; a new run with
    train.init_generator and train.init_critic starts from both (f16-rounded); a critic of
    another architecture or a missing file is refused, naming it."""
    run, _ = wgan_run
    out = tmp_path / "export"
    args = ["train", "--run-dir", str(run), "--resume", "--quiet", "--export", str(out)]
    assert main([*args, "--dtype", "f16", "--critic-dir", str(out)]) == 0
    critic_file = out / "default.critic.safetensors"
    saved = load_file(str(critic_file))
    trained = load_checkpoint(run / "last.pt")["critic"]
    assert set(saved) == set(trained) and all(v.dtype == torch.float16 for v in saved.values())
    sets = (f'train.init_generator="{out / "default.json"}"', f'train.init_critic="{critic_file}"')
    trainer = Trainer(tiny_config(dataset, *sets), tmp_path / "go-on", progress=False)
    for name, tensor in trainer.critic.state_dict().items():
        assert torch.equal(tensor, saved[name].float()), name
    fresh = Trainer(tiny_config(dataset), tmp_path / "fresh", progress=False)
    assert not torch.equal(
        fresh.critic.state_dict()["head.0.weight"], trainer.critic.state_dict()["head.0.weight"]
    )
    wider = tiny_config(dataset, sets[1], "model.critic_branch_out=8")
    with pytest.raises(TrainError, match="another architecture"):
        Trainer(wider, tmp_path / "wider", progress=False)
    missing = tiny_config(dataset, f'train.init_critic="{tmp_path / "none.safetensors"}"')
    with pytest.raises(TrainError, match="cannot read"):
        Trainer(missing, tmp_path / "missing", progress=False)


def test_the_speed_distribution_loss_joins_the_generator_step_when_weighted(dataset, tmp_path):
    """train.lambda_speed > 0 adds the speed-distribution loss (logged as "speed") to the
    generator's loss; at 0 (the default) the step is the paper's."""
    steps = {}
    for weight in (0.0, 2.0):
        trainer = Trainer(
            tiny_config(dataset, f"train.lambda_speed={weight}"),
            tmp_path / str(weight),
            progress=False,
        )
        steps[weight] = trainer.train_step()
    assert "speed" not in steps[0.0]
    out = steps[2.0]
    assert np.isfinite(out["speed"]) and out["speed"] > 0
    expected = out["adversarial"] + out["continuity"] + 2.0 * out["speed"]
    assert out["loss_generator"] == pytest.approx(expected, rel=1e-5)


def test_the_speed_tail_loss_joins_the_generator_step_when_weighted(dataset, tmp_path):
    """train.lambda_speed_tail > 0 adds the speed-tail loss (logged as "speed_tail"), with or
    without the speed-distribution loss beside it."""
    out = Trainer(
        tiny_config(dataset, "train.lambda_speed_tail=3.0", "train.speed_tail_quantile=0.9"),
        tmp_path,
        progress=False,
    ).train_step()
    assert "speed" not in out and np.isfinite(out["speed_tail"]) and out["speed_tail"] > 0
    expected = out["adversarial"] + out["continuity"] + 3.0 * out["speed_tail"]
    assert out["loss_generator"] == pytest.approx(expected, rel=1e-5)


def test_the_seam_loss_joins_the_generator_step_when_weighted(dataset, tmp_path):
    """train.lambda_seam > 0 adds the seam loss (logged as "seam") to the generator's loss."""
    out = Trainer(
        tiny_config(dataset, "train.lambda_seam=2.0"), tmp_path, progress=False
    ).train_step()
    assert np.isfinite(out["seam"]) and out["seam"] > 0
    expected = out["adversarial"] + out["continuity"] + 2.0 * out["seam"]
    assert out["loss_generator"] == pytest.approx(expected, rel=1e-5)


def test_speed_position_bins_give_the_seam_a_group_of_its_own(dataset, tmp_path):
    """With train.speed_position_bins = 4 the two steps after the seed are one group and the
    other steps three runs in window order; a fake that differs from the real only by a jerk at
    the seam costs that group's distance, diluted over every frame with one bin."""
    assert SpeedFrames.position_bins(34, 4, 1) is None
    bins = SpeedFrames.position_bins(34, 4, 4).tolist()
    assert len(bins) == 33 and bins[3:5] == [0, 0]
    others = bins[:3] + bins[5:]
    assert others == sorted(others) and set(others) == {1, 2, 3}
    assert max(others.count(b) for b in (1, 2, 3)) - min(others.count(b) for b in (1, 2, 3)) <= 1

    trainer = Trainer(
        tiny_config(dataset, "train.speed_position_bins=4"), tmp_path / "bins", progress=False
    )
    pooled = Trainer(tiny_config(dataset), tmp_path / "pooled", progress=False)
    audio, real, _, _ = trainer.sampler.batch(0, 0, 0, 8, 0.0, slice(None))
    fake = real.clone()
    fake[:, 4:] += 0.5  # a jump into frame 4: only the step from frame 3 to 4 changes
    seam = trainer._speed_frames.loss(fake, real, audio).item()
    diluted = pooled._speed_frames.loss(fake, real, audio).item()
    assert trainer._speed_frames.loss(real, real, audio).item() == pytest.approx(0.0, abs=1e-6)
    assert seam > 3 * diluted > 0


def test_per_effector_speed_groups_tell_a_resting_hand_from_the_fastest_one(dataset, tmp_path):
    """train.speed_per_effector: each effector's speeds form groups of their own, whose
    maximum is the pooled (fastest-effector) speed; the loss is the mean of the per-effector
    distances, and a fake whose left arm never moves costs more there than in the pooled loss,
    which only sees the fastest effector."""
    each = Trainer(
        tiny_config(dataset, "train.speed_per_effector=true"), tmp_path / "each", progress=False
    )
    pooled = Trainer(tiny_config(dataset), tmp_path / "pooled", progress=False)
    audio, real, _, _ = each.sampler.batch(0, 0, 0, 16, 0.0, slice(None))
    speeds = each._speed_frames.speeds(real)
    assert speeds.shape == real.shape[:1] + (real.shape[1] - 1, 3)
    assert torch.allclose(speeds.amax(dim=-1), pooled._speed_frames.speeds(real))
    groups = each._speed_frames.groups(audio)
    assert torch.equal(groups // 3, pooled._speed_frames.groups(audio)[..., None].expand_as(groups))
    assert torch.equal(groups % 3, torch.arange(3).expand_as(groups))

    left = skeleton.MODEL_JOINTS.index("LeftShoulder") * 3
    fake = real.clone()
    fake[:, :, left : left + 12] = real[:, :1, left : left + 12]
    fake_speeds = each._speed_frames.speeds(fake)
    by_hand = [
        losses.speed_distribution_loss(fake_speeds[..., e], speeds[..., e], groups[..., e] // 3)
        for e in range(3)
    ]
    apart = each._speed_frames.loss(fake, real, audio).item()
    assert apart == pytest.approx(torch.stack(by_hand).mean().item(), rel=1e-5)
    assert each._speed_frames.loss(real, real, audio).item() == pytest.approx(0.0, abs=1e-6)
    assert apart > 2 * pooled._speed_frames.loss(fake, real, audio).item() > 0


def test_rest_frames_come_after_the_last_speech_and_take_a_class_of_their_own(dataset, tmp_path):
    """rest_mask marks frames train.speed_rest_s or more after their file's last speech (and
    those before its first); with it, fake motion in rest frames is matched against real rest
    frames only, not against the motion of unvoiced speech."""
    frames = 200
    audio = np.zeros((frames, 3), dtype=np.float32)
    audio[:, POWER_COL] = -70.0
    audio[50:100, POWER_COL] = -20.0
    audio[50:100, VOICED_COL] = 1.0
    split = Split(
        audio=audio,
        motion=np.zeros((frames, 36), dtype=np.float32),
        labels=np.full(frames, -1, dtype=np.int16),
        offsets=np.array([0, frames]),
        file_ids=("a",),
    )
    assert not rest_mask(split, 0).any()
    rest = rest_mask(split, 30)
    assert rest[:50].all() and not rest[50:129].any() and rest[129:].all()

    config = tiny_config(dataset, "train.speed_rest_s=0.5")
    trainer = Trainer(config, tmp_path, progress=False)
    audio_b, real, _, rest_b = trainer.sampler.batch(0, 0, 0, 64, 0.0, slice(None))
    assert rest_b.shape == real.shape[:2] and rest_b.any() and (~rest_b).any()
    frames_rest = rest_b[:, 1:]
    fake = real.clone()
    fake[:, 1:][frames_rest] += 0.3 * torch.randn_like(fake[:, 1:][frames_rest])
    apart = trainer._speed_frames.loss(fake, real, audio_b, rest_b).item()
    pooled = trainer._speed_frames.loss(fake, real, audio_b).item()
    assert trainer._speed_frames.loss(real, real, audio_b, rest_b).item() == pytest.approx(
        0.0, abs=1e-6
    )
    assert apart > pooled > 0


def test_the_live_consistency_loss_compares_with_the_output_for_the_heard_frames_only(
    dataset, tmp_path
):
    """train.lambda_live: each window is generated again with its audio cut to the normalised
    mean (0) after a random number of heard frames, and the two outputs are compared on the
    frames shown from that estimate, train.live_lookahead_frames before the newest heard one."""
    config = tiny_config(dataset, "train.lambda_live=5.0", "train.live_lookahead_frames=2")
    trainer = Trainer(config, tmp_path, progress=False)
    audio, real, first, seed, _ = trainer._batch(0)
    z = trainer._noise(len(real))
    calls = []

    def generator(a, noise, s):
        """Each frame's output is the sum of the audio from it to the chunk's end: cutting the
        audio changes every shown frame."""
        calls.append(a)
        future = a.sum(dim=-1).flip(1).cumsum(dim=1).flip(1)
        return future[..., None].expand(-1, -1, real.shape[-1]) + noise[:, :1, None]

    trainer.g_model = generator
    fake = generator(audio, z, seed)
    loss = trainer._live_consistency(audio, z, seed, first, fake)
    cut = calls[-1]
    heard = (cut != 0).any(dim=-1).sum(dim=1)
    expected = []
    for b in range(len(audio)):
        h = int(heard[b])
        assert (cut[b, h:] == 0).all() and torch.equal(cut[b, :h], audio[b, :h])
        assert config.model.seed_frames + 2 < h < config.model.chunk_frames
        expected.append(
            (fake[b, : h - 2] - generator(cut[b : b + 1], z[b : b + 1], seed)[0, : h - 2]).abs()
        )
    want = torch.cat([e.reshape(-1) for e in expected]).mean()
    assert want > 0
    torch.testing.assert_close(loss, want)
    out = Trainer(config, tmp_path / "step", progress=False).train_step()
    assert np.isfinite(out["live"])
