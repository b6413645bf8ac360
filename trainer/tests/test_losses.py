"""WGAN-GP and continuity losses against hand-computed values."""

from pathlib import Path

import pytest
import torch
import torch.nn.functional as F  # noqa: N812

from gesticulate_trainer import losses, motion_stats
from gesticulate_trainer.model import Critic


def linear_critic(weight):
    """D(audio, pose) = sum(weight * pose): its gradient w.r.t. the pose is `weight` everywhere."""
    return lambda audio, pose: (pose * weight).sum(dim=(1, 2))


def test_gradient_penalty_of_a_linear_critic_is_exact():
    torch.manual_seed(0)
    weight = torch.randn(1, 34, 36)
    real, fake = torch.randn(5, 34, 36), torch.randn(5, 34, 36)
    audio = torch.randn(5, 34, 3)
    alpha = losses.interpolation_alpha(5, "sample", torch.Generator().manual_seed(1), "cpu")
    out = losses.critic_losses(linear_critic(weight), audio, real, fake, alpha, lambda_gp=10.0)
    expected_gp = (weight.norm() - 1.0) ** 2
    torch.testing.assert_close(out["gradient_penalty"], expected_gp)
    w = (real * weight).sum(dim=(1, 2)).mean() - (fake * weight).sum(dim=(1, 2)).mean()
    torch.testing.assert_close(out["wasserstein"], w)
    torch.testing.assert_close(out["loss"], -w + 10.0 * expected_gp)


def test_gradient_penalty_is_taken_at_the_interpolated_points():
    # D = sum(pose^2) / 2 has gradient pose: the penalty reveals where it was evaluated.
    def critic(audio, pose):
        return 0.5 * (pose**2).sum(dim=(1, 2))

    real, fake = torch.full((2, 34, 36), 1.0), torch.zeros(2, 34, 36)
    alpha = torch.tensor([0.25, 0.75]).reshape(2, 1, 1)
    out = losses.critic_losses(critic, torch.zeros(2, 34, 3), real, fake, alpha, 1.0)
    norms = alpha.flatten() * (34 * 36) ** 0.5
    torch.testing.assert_close(out["gradient_penalty"], ((norms - 1) ** 2).mean())


def test_alpha_per_sample_or_per_batch():
    g = torch.Generator().manual_seed(0)
    per_sample = losses.interpolation_alpha(64, "sample", g, "cpu").flatten()
    per_batch = losses.interpolation_alpha(64, "batch", g, "cpu").flatten()
    assert per_sample.unique().numel() == 64
    assert per_batch.unique().numel() == 1
    assert 0 <= per_sample.min() and per_sample.max() < 1


def test_continuity_loss_is_huber_summed_over_seed_frames():
    torch.manual_seed(0)
    generated = torch.randn(3, 34, 36) * 2
    seed = torch.zeros(3, 34, 36)
    seed[:, :4] = torch.randn(3, 4, 36)
    expected = F.huber_loss(generated[:, :4], seed[:, :4], reduction="sum", delta=1.0) / 3
    torch.testing.assert_close(losses.continuity_loss(generated, seed, 4), expected)
    # Frames after the seed never count.
    changed = generated.clone()
    changed[:, 4:] += 100
    torch.testing.assert_close(losses.continuity_loss(changed, seed, 4), expected)
    same = seed.clone()
    assert losses.continuity_loss(same, seed, 4).item() == 0.0
    # Masked samples (first chunks, no seed) are left out of the mean.
    mask = torch.tensor([True, False, True])
    per = F.huber_loss(generated[:, :4], seed[:, :4], reduction="none").sum(dim=(1, 2))
    torch.testing.assert_close(
        losses.continuity_loss(generated, seed, 4, mask), (per[0] + per[2]) / 2
    )


def test_reconstruction_losses():
    a, b = torch.zeros(2, 3), torch.full((2, 3), 2.0)
    assert losses.reconstruction_loss(a, b, "l1").item() == 2.0
    assert losses.reconstruction_loss(a, b, "mse").item() == 4.0


def _critic_and_batch(batch: int = 6):
    from gesticulate_trainer.config import load_config

    config = load_config(
        Path(__file__).resolve().parents[1] / "configs" / "tiny.toml", []
    ).critic_config()
    torch.manual_seed(0)
    critic = Critic(config).double()
    g = torch.Generator().manual_seed(2)
    audio = torch.randn(batch, 34, 3, generator=g, dtype=torch.float64)
    real = torch.randn(batch, 34, 36, generator=g, dtype=torch.float64)
    fake = torch.randn(batch, 34, 36, generator=g, dtype=torch.float64)
    alpha = losses.interpolation_alpha(batch, "sample", g, "cpu").double()
    return critic, audio, real, fake, alpha


def _loss_and_grads(critic, *args, **kwargs):
    critic.zero_grad(set_to_none=True)
    out = losses.critic_losses(critic, *args, lambda_gp=10.0, **kwargs)
    out["loss"].backward()
    return out, [p.grad.clone() for p in critic.parameters()]


def test_gradient_penalty_on_its_own_forward_gives_the_joint_loss_and_gradients():
    critic, audio, real, fake, alpha = _critic_and_batch()
    joint, g_joint = _loss_and_grads(critic, audio, real, fake, alpha, separate=False)
    own, g_own = _loss_and_grads(critic, audio, real, fake, alpha, separate=True)
    for key in ("loss", "wasserstein", "gradient_penalty"):
        torch.testing.assert_close(own[key], joint[key], rtol=1e-10, atol=1e-12)
    for a, b in zip(g_own, g_joint, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-8, atol=1e-10)
    assert joint["gradient_penalty"] > 0  # a real penalty, not a trivial zero


def test_gradient_penalty_on_a_sub_batch_uses_only_its_rows():
    critic, audio, real, fake, alpha = _critic_and_batch()
    sub, _ = _loss_and_grads(critic, audio, real, fake, alpha, separate=True, gp_batch=2)
    first_two, _ = _loss_and_grads(critic, audio[:2], real[:2], fake[:2], alpha[:2], separate=True)
    whole, _ = _loss_and_grads(critic, audio, real, fake, alpha, separate=True)
    torch.testing.assert_close(sub["gradient_penalty"], first_two["gradient_penalty"])
    torch.testing.assert_close(sub["wasserstein"], whole["wasserstein"])
    assert abs(sub["gradient_penalty"].item() - whole["gradient_penalty"].item()) > 1e-6
    # The joint forward with a sub-batch takes the same rows.
    joint_sub, _ = _loss_and_grads(critic, audio, real, fake, alpha, separate=False, gp_batch=2)
    torch.testing.assert_close(joint_sub["loss"], sub["loss"], rtol=1e-10, atol=1e-12)


def test_point_speeds_are_each_points_distance_per_frame():
    # Point 0 moves 1 cm a frame along x, point 1 moves 3 cm a frame along y from frame 2 on.
    frames = torch.arange(5, dtype=torch.float64)
    points = torch.zeros(1, 5, 2, 3, dtype=torch.float64)
    points[0, :, 0, 0] = frames
    points[0, 2:, 1, 1] = 3.0 * (frames[2:] - 1.0)
    speeds = motion_stats.point_speeds(points, fps=20.0, floor_cm2=1e-6)
    # A still point moves sqrt(1e-6) cm a frame: the floor under the norm.
    still = 20.0 * 1e-3
    expected = torch.tensor(
        [[20.0, still], [20.0, 60.0], [20.0, 60.0], [20.0, 60.0]], dtype=torch.float64
    )
    torch.testing.assert_close(speeds[0], expected, rtol=0.0, atol=1e-4)


def test_speed_distribution_loss_is_the_log_speed_wasserstein_distance_per_group():
    torch.manual_seed(0)
    real = torch.rand(4, 10) * 30.0
    groups = (torch.rand(4, 10) < 0.4).long()
    # Fakes whose log(1 + speed) is the reals' shifted by 0.3, reordered within each group:
    # every group's distance is exactly 0.3.
    fake_log = torch.log1p(real) + 0.3
    for value in (0, 1):
        mask = groups == value
        fake_log[mask] = fake_log[mask][torch.randperm(int(mask.sum()))]
    loss = losses.speed_distribution_loss(torch.expm1(fake_log), real, groups)
    torch.testing.assert_close(loss, torch.tensor(0.3), rtol=0.0, atol=1e-5)
    # Still and moving frames swapped between two groups: pooled they match, per group not.
    still, moving = torch.full((1, 6), 1.0), torch.full((1, 6), 20.0)
    fake = torch.cat([still, moving], dim=1)
    real = torch.cat([moving, still], dim=1)
    halves = torch.cat([torch.zeros(1, 6), torch.ones(1, 6)], dim=1).long()
    pooled = losses.speed_distribution_loss(fake, real, torch.zeros_like(halves))
    torch.testing.assert_close(pooled, torch.tensor(0.0))
    expected = torch.log1p(torch.tensor(20.0)) - torch.log1p(torch.tensor(1.0))
    torch.testing.assert_close(losses.speed_distribution_loss(fake, real, halves), expected)


def test_speed_distribution_loss_pulls_fake_speeds_towards_the_reals():
    real = torch.full((2, 8), 2.0)
    fake = torch.full((2, 8), 30.0, requires_grad=True)
    losses.speed_distribution_loss(fake, real, torch.zeros(2, 8, dtype=torch.long)).backward()
    assert (fake.grad > 0).all()


def test_speed_tail_loss_compares_only_each_groups_fastest_frames_in_m_per_s():
    # Ten frames per group, speeds 0..90 cm/s; at quantile 0.8 the tail is the top two.
    real = torch.arange(0.0, 100.0, 10.0).repeat(2)[None]
    groups = torch.cat([torch.zeros(10), torch.ones(10)]).long()[None]
    fake = real.clone()
    fake[0, :8] += 500.0  # group 0's slow frames, now the fastest: its tail is them
    fake[0, 18:] -= 40.0  # group 1's two fastest frames, now 40 and 50 cm/s
    loss = losses.speed_tail_loss(fake, real, groups, 0.8)
    # Group 0: fake tail 560, 570 against 80, 90 -> 4.8 m/s; group 1: 60, 70 -> 0.2 m/s.
    torch.testing.assert_close(loss, torch.tensor((4.8 + 0.2) / 2), rtol=0.0, atol=1e-5)
    # Moving the frames below the tail changes nothing.
    slow = real.clone()
    slow[0, :8] = 0.0
    torch.testing.assert_close(losses.speed_tail_loss(slow, real, groups, 0.8), torch.tensor(0.0))
    assert losses.speed_distribution_loss(slow, real, groups) > 0


def test_speed_tail_loss_pushes_slow_peaks_up():
    real = torch.linspace(0.0, 120.0, 16)[None]
    fake = (real * 0.6).requires_grad_(True)
    losses.speed_tail_loss(fake, real, torch.zeros(1, 16, dtype=torch.long), 0.75).backward()
    assert (fake.grad[0, -4:] < 0).all() and (fake.grad[0, :-4] == 0).all()


def test_live_consistency_loss_is_the_mean_absolute_difference_over_shown_frames():
    full = torch.zeros(2, 6, 3)
    live = torch.zeros(2, 6, 3)
    live[0, :2] = 0.5  # shown: counts
    live[0, 4:] = 9.0  # not shown: ignored
    live[1, 0] = -1.0  # shown
    shown = torch.tensor([[1, 1, 1, 0, 0, 0], [1, 1, 0, 0, 0, 0]], dtype=torch.bool)
    loss = losses.live_consistency_loss(full, live, shown)
    expected = (2 * 3 * 0.5 + 3 * 1.0) / (5 * 3)
    torch.testing.assert_close(loss, torch.tensor(expected))


def test_seam_loss_sees_a_jerk_after_the_seed_and_nothing_else():
    """Zero for identical motion and for differences away from the seam; a jump into the
    first generated frame costs, per dimension, the change of acceleration it makes."""
    torch.manual_seed(0)
    real = torch.randn(32, 34, 3).cumsum(dim=1) * 0.1
    assert losses.seam_loss(real, real, 4).item() == pytest.approx(0.0, abs=1e-7)
    late = real.clone()
    late[:, 20:] += 1.0  # a jump far from the seam
    assert losses.seam_loss(late, real, 4).item() == pytest.approx(0.0, abs=1e-6)
    jump = real.clone()
    jump[:, 4:, 0] += 1.0  # frame 4 leaps by 1 in dimension 0
    loss = losses.seam_loss(jump, real, 4).item()
    # Second differences centred on frames 3 and 4 move by +1 and -1, the one on 5 not at all:
    # the sorted distance of dimension 0 is at most 2/3 and the others add nothing.
    assert 0.3 < loss <= 2.0 / 3.0 + 1e-6
