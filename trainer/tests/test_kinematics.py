"""Forward kinematics of the model skeleton and of BVH files."""

import numpy as np
import pytest
import torch

from gesticulate_trainer import bvh, kinematics, rotations, skeleton

P = kinematics.MODEL_POINT_NAMES.index


def test_rest_pose_is_a_t_pose_facing_plus_z():
    pts = kinematics.model_points_cm(np.zeros((1, 12, 3)))[0]
    np.testing.assert_allclose(pts[:13], skeleton.rest_positions_cm(), atol=1e-12)
    left, right = pts[P("LeftHandTip")], pts[P("RightHandTip")]
    assert left[0] < -55 and right[0] > 55
    assert left[1] == pytest.approx(right[1])
    assert pts[P("HeadTop")][1] > pts[P("Head")][1] > left[1]
    # The head bone leans slightly forward; the middle finger tip slightly behind the wrist.
    assert left[2] < 0


def test_quarter_turns_move_the_arms_where_expected():
    pose = np.zeros((1, 12, 3))
    pose[0, skeleton.model_joint_index("LeftArm")] = [0, 0, np.pi / 2]  # -X arm swings to -Y
    pose[0, skeleton.model_joint_index("RightForeArm")] = [0, np.pi / 2, 0]  # +X -> -Z
    pts = kinematics.model_points_cm(pose)[0]
    shoulder, hand = pts[P("LeftArm")], pts[P("LeftHandTip")]
    arm_cm = 15.3019 + 17.165703 + 13.936119
    np.testing.assert_allclose(hand - shoulder, [0.0, -arm_cm, -0.671109], atol=1e-9)
    elbow, tip = pts[P("RightForeArm")], pts[P("RightHandTip")]
    np.testing.assert_allclose(tip - elbow, [-0.671109, 0.0, -(17.165699 + 13.93615)], atol=1e-9)


def test_bone_lengths_are_preserved_under_random_poses():
    rng = np.random.default_rng(4)
    pts = kinematics.model_points_cm(rng.normal(size=(30, 12, 3)))
    rest = kinematics.model_points_cm(np.zeros((1, 12, 3)))
    for parent, child in kinematics.model_bones():
        lengths = np.linalg.norm(pts[:, child] - pts[:, parent], axis=-1)
        rest_length = np.linalg.norm(rest[0, child] - rest[0, parent])
        np.testing.assert_allclose(lengths, rest_length, atol=1e-9)


def test_bvh_fk_agrees_with_model_fk():
    rng = np.random.default_rng(8)
    motion = rng.normal(scale=0.6, size=(5, 12, 3))
    clip = bvh.model_motion_to_bvh(motion)
    pts, bones = kinematics.bvh_points_cm(clip)
    ours = kinematics.model_points_cm(motion)
    np.testing.assert_allclose(pts, ours, atol=1e-6)
    assert len(bones) == 15


def test_cmu_pirouette_has_a_plausible_body(shared_asset):
    clip = bvh.read_bvh(shared_asset("motion/cmu_pirouette.bvh"))
    pts, _ = kinematics.bvh_points_cm(clip)
    names = [j.name for j in clip.joints]
    head, foot = pts[:, names.index("head")], pts[:, names.index("rFoot")]
    height = head[:, 1] - foot[:, 1]
    # A standing dancer: head well above the feet in every frame; the hips travel.
    assert np.all(height > 50)
    assert np.ptp(pts[:, 0, 0]) > 1.0


def test_torch_rotation_matrices_match_the_quaternion_path_and_have_finite_gradients_at_rest():
    rng = np.random.default_rng(3)
    rotvecs = np.concatenate(
        [rng.normal(size=(50, 3)), 1e-6 * rng.normal(size=(5, 3)), np.zeros((1, 3))]
    )
    ours = kinematics.rotvec_to_matrix_torch(torch.from_numpy(rotvecs)).numpy()
    np.testing.assert_allclose(ours, rotations.rotvec_to_matrix(rotvecs), atol=1e-12)
    rest = torch.zeros(2, 12, 3, dtype=torch.float64, requires_grad=True)
    kinematics.model_points_torch(rest)[..., kinematics.RIGHT_HAND_TIP, :].sum().backward()
    assert torch.isfinite(rest.grad).all() and rest.grad.abs().sum() > 0
