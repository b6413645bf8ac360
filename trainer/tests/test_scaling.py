"""Per-joint / per-part motion scaling, and folding a change of scale into a generator."""

import numpy as np
import pytest
import torch

from gesticulate_trainer import scaling
from gesticulate_trainer.export import TINY_CONFIG
from gesticulate_trainer.model import Generator

CONSTANT = [12, 13, 21, 23, 24, 25, 33, 35]


def _std() -> np.ndarray:
    std = np.random.default_rng(0).uniform(0.003, 0.4, 36)
    std[CONSTANT] = 1.0  # as prepare stores them
    return std


def test_scales_share_one_value_per_group_and_leave_constant_dims_at_one():
    std = _std()
    assert np.allclose(scaling.motion_scales(std, CONSTANT, "dimension"), std)
    joint = scaling.motion_scales(std, CONSTANT, "joint")
    # LeftHand (dims 21-23): 21 and 23 are constant, so its scale is dim 22's own std.
    assert joint[22] == pytest.approx(std[22]) and joint[21] == joint[23] == 1.0
    # Spine (0-2): the RMS of its three stds.
    assert np.allclose(joint[:3], np.sqrt(np.mean(std[:3] ** 2)))
    part = scaling.motion_scales(std, CONSTANT, "part")
    right_arm = [d for d in range(24, 36) if d not in CONSTANT]
    assert np.allclose(part[right_arm], np.sqrt(np.mean(std[right_arm] ** 2)))
    assert np.all(part[CONSTANT] == 1.0)
    whole = scaling.motion_scales(std, CONSTANT, "global")
    live = [d for d in range(36) if d not in CONSTANT]
    assert np.allclose(whole[live], np.sqrt(np.mean(std[live] ** 2)))
    with pytest.raises(ValueError, match="unknown"):
        scaling.motion_scales(std, CONSTANT, "limb")


@pytest.mark.parametrize("mode", ["joint", "part", "global"])
def test_folding_a_new_scale_keeps_the_motion_in_radians(mode):
    torch.manual_seed(0)
    old_std, mean = _std(), np.random.default_rng(1).normal(0, 0.1, 36)
    new_std = scaling.motion_scales(old_std, CONSTANT, mode)
    old = Generator(TINY_CONFIG).double().eval()
    new = Generator(TINY_CONFIG).double().eval()
    new.load_state_dict(old.state_dict())
    scaling.fold_motion_scale(new, old_std, new_std)
    g = torch.Generator().manual_seed(2)
    audio = torch.randn(4, 34, 3, generator=g, dtype=torch.float64)
    z = torch.randn(4, 20, generator=g, dtype=torch.float64)
    pose = torch.as_tensor(mean) + 0.3 * torch.randn(4, 34, 36, generator=g, dtype=torch.float64)
    pose[0] = torch.as_tensor(mean)  # a first chunk: all-zero seed in either scaling
    old_seed, new_seed = torch.zeros_like(pose), torch.zeros_like(pose)
    old_seed[1:, :4] = (pose[1:, :4] - torch.as_tensor(mean)) / torch.as_tensor(old_std)
    new_seed[1:, :4] = (pose[1:, :4] - torch.as_tensor(mean)) / torch.as_tensor(new_std)
    with torch.no_grad():
        a = old(audio, z, old_seed) * torch.as_tensor(old_std) + torch.as_tensor(mean)
        b = new(audio, z, new_seed) * torch.as_tensor(new_std) + torch.as_tensor(mean)
    torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
    # Without the fold the same weights would move differently.
    with torch.no_grad():
        c = old(audio, z, new_seed) * torch.as_tensor(new_std) + torch.as_tensor(mean)
    assert (a - c).abs().max() > 1e-3
