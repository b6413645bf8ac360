"""The generator and critic follow docs/DESIGN.md 5-6."""

from dataclasses import replace

import pytest
import torch

from gesticulate_trainer.export import TINY_CONFIG
from gesticulate_trainer.model import (
    Critic,
    CriticConfig,
    Generator,
    GeneratorConfig,
    conv_lengths,
    parameter_count,
)


def expected_generator_parameters(c: GeneratorConfig) -> int:
    def linear(i: int, o: int) -> int:
        return i * o + o

    def bigru(i: int, h: int) -> int:
        return 2 * (3 * h * i + 3 * h * h + 2 * 3 * h)

    return (
        linear(c.audio_dim, c.audio_hidden)
        + linear(c.audio_hidden, c.audio_out)
        + linear(c.noise_dim, c.noise_hidden)
        + linear(c.noise_hidden, c.noise_out)
        + bigru(c.gru_input, c.gru_hidden)
        + bigru(c.gru_hidden, c.gru_hidden)
        + 2 * 2 * c.chunk_frames * c.gru_hidden
        + linear(c.gru_hidden, c.out_hidden)
        + linear(c.out_hidden, c.pose_dim)
    )


def test_generator_parameter_count_is_the_papers():
    g = Generator()
    n = parameter_count(g)
    assert n == expected_generator_parameters(GeneratorConfig())
    assert 1_700_000 <= n <= 1_750_000  # "about 1.72 M"


def test_generator_uses_pytorch_gru_names():
    names = set(Generator().state_dict())
    for layer in ("gru1", "gru2"):
        for kind in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            assert f"{layer}.{kind}_l0" in names
            assert f"{layer}.{kind}_l0_reverse" in names


def test_generator_shapes_and_noise_matter():
    torch.manual_seed(0)
    g = Generator().eval()
    audio = torch.randn(2, 34, 3)
    seed = torch.zeros(2, 34, 36)
    z1, z2 = torch.randn(2, 20), torch.randn(2, 20)
    with torch.no_grad():
        y1, y1b, y2 = g(audio, z1, seed), g(audio, z1, seed), g(audio, z2, seed)
    assert y1.shape == (2, 34, 36)
    assert torch.equal(y1, y1b)  # eval mode is deterministic
    assert (y1 - y2).abs().max() > 1e-3  # noise changes the output


def test_generator_directions_are_summed():
    """A backward-only change at the last frame reaches frame 0 only through the reverse GRU."""
    torch.manual_seed(1)
    g = Generator().eval()
    audio = torch.randn(1, 34, 3)
    z = torch.randn(1, 20)
    seed = torch.zeros(1, 34, 36)
    changed = audio.clone()
    changed[0, -1] += 3.0
    with torch.no_grad():
        y, y_changed = g(audio, z, seed), g(changed, z, seed)
    assert (y[0, 0] - y_changed[0, 0]).abs().max() > 0


def test_critic_shapes_and_parameter_count():
    c = CriticConfig()
    assert conv_lengths(c) == [32, 15, 13, 5, 3, 1]
    critic = Critic(c)
    score = critic(torch.randn(3, 34, 3), torch.randn(3, 34, 36))
    assert score.shape == (3,)

    def linear(i: int, o: int) -> int:
        return i * o + o

    convs = sum(i * o * k + o for i, o, k, _ in c.convs)
    norms = sum(
        2 * o * t for (_, o, _, _), t in zip(c.convs[:-1], conv_lengths(c)[:-1], strict=True)
    )
    expected = (
        linear(3, 32) + linear(32, 64) + linear(36, 32) + linear(32, 64)
        + convs + norms
        + linear(1024, 256) + linear(256, 64) + linear(64, 1)
    )  # fmt: skip
    assert parameter_count(critic) == expected


def test_velocity_critic_sees_frame_differences():
    """With velocity_scale the pose branch takes [pose, scale * diff(pose)]: a hold (every
    difference zero) scores as it would without the velocity inputs, moving poses do not."""
    torch.manual_seed(0)
    plain = Critic(CriticConfig())
    torch.manual_seed(0)
    moving = Critic(CriticConfig(velocity_scale=10.0))
    assert moving.pose_net[0].in_features == 72
    # Copy the shared weights so that the two critics differ only in the velocity inputs.
    with torch.no_grad():
        moving.pose_net[0].weight[:, :36] = plain.pose_net[0].weight
        moving.pose_net[0].weight[:, 36:] = 0.0
        moving.pose_net[0].bias.copy_(plain.pose_net[0].bias)
    for name, tensor in plain.state_dict().items():
        if not name.startswith("pose_net.0."):
            moving.state_dict()[name].copy_(tensor)
    audio, pose = torch.randn(2, 34, 3), torch.randn(2, 34, 36)
    assert torch.allclose(moving(audio, pose), plain(audio, pose), atol=1e-6)
    # The velocity weights act on scale * (pose[t] - pose[t-1]), zero on the first frame.
    with torch.no_grad():
        moving.pose_net[0].weight[:, 36:] = torch.randn(32, 36) * 0.1
    hold = pose[:, :1].expand(-1, 34, -1)
    assert torch.allclose(moving(audio, hold), plain(audio, hold), atol=1e-6)
    assert not torch.allclose(moving(audio, pose), plain(audio, pose), atol=1e-3)


@pytest.mark.parametrize("rate", [0.0, 0.3])
def test_dropout_is_the_configured_rate_in_train_mode_and_off_in_eval_mode(rate):
    config = replace(TINY_CONFIG, dropout=rate)
    torch.manual_seed(0)
    model = Generator(config)
    audio = torch.randn(64, config.chunk_frames, config.audio_dim)
    z, seed = torch.randn(64, config.noise_dim), torch.zeros(64, config.chunk_frames, 36)
    captured = []
    model.dropout.register_forward_hook(lambda m, i, o: captured.append((i[0], o)))
    model.train()
    a, b = model(audio, z, seed), model(audio, z, seed)
    x, y = captured[0]
    dropped = (y == 0) & (x != 0)
    assert dropped.float().mean().item() == pytest.approx(rate, abs=0.01)
    kept = y != 0
    torch.testing.assert_close(y[kept], x[kept] / (1 - rate))  # inverted dropout
    assert torch.equal(a, b) == (rate == 0.0)
    model.eval()
    c, d = model(audio, z, seed), model(audio, z, seed)
    assert torch.equal(c, d)
    if rate == 0.0:
        assert torch.equal(a, c)


def test_constant_dims_are_exactly_zero_and_get_no_gradient():
    torch.manual_seed(1)
    model = Generator(TINY_CONFIG)
    model.set_constant_dims([12, 35])
    assert model.constant_dims == (12, 35)
    assert "live_mask" not in model.state_dict()  # not exported: the Rust loader reads weights
    audio = torch.randn(3, TINY_CONFIG.chunk_frames, TINY_CONFIG.audio_dim)
    seed = torch.randn(3, TINY_CONFIG.chunk_frames, 36)
    out = model(audio, torch.randn(3, TINY_CONFIG.noise_dim), seed)
    assert torch.all(out[..., [12, 35]] == 0) and torch.all(out[..., :12] != 0)
    out.square().sum().backward()
    last = model.out_net[-1]
    assert torch.all(last.weight.grad[[12, 35]] == 0) and torch.all(last.bias.grad[[12, 35]] == 0)
    assert last.bias.grad[0] != 0
    # Even weights loaded afterwards (a fine-tune from an old export) cannot move them.
    with torch.no_grad():
        last.bias.fill_(0.5)
    assert torch.all(model(audio, torch.randn(3, TINY_CONFIG.noise_dim), seed)[..., 12] == 0)
