"""Rotation maths against scipy.spatial.transform.Rotation (an independent implementation)."""

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesticulate_trainer import rotations

ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]


@pytest.fixture
def angles_deg():
    rng = np.random.default_rng(7)
    return rng.uniform([-180, -89, -180], [180, 89, 180], size=(200, 3))


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrix_matches_scipy_intrinsic(order, angles_deg):
    ours = rotations.euler_to_matrix(angles_deg, order)
    ref = Rotation.from_euler(order, angles_deg, degrees=True).as_matrix()
    np.testing.assert_allclose(ours, ref, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_round_trip_and_scipy_angles(order, angles_deg):
    matrix = rotations.euler_to_matrix(angles_deg, order)
    back = rotations.matrix_to_euler(matrix, order)
    np.testing.assert_allclose(back, angles_deg, atol=1e-9)
    ref = Rotation.from_matrix(matrix).as_euler(order, degrees=True)
    np.testing.assert_allclose(back, ref, atol=1e-8)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YXZ"])
def test_gimbal_lock_still_reproduces_the_matrix(order):
    angles = np.array([[30.0, 90.0, 20.0], [-40.0, -90.0, 10.0]])
    matrix = rotations.euler_to_matrix(angles, order)
    back = rotations.matrix_to_euler(matrix, order)
    np.testing.assert_allclose(rotations.euler_to_matrix(back, order), matrix, atol=1e-9)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_rotvec_matches_scipy(order, angles_deg):
    ours = rotations.euler_to_rotvec(angles_deg, order)
    ref = Rotation.from_euler(order, angles_deg, degrees=True).as_rotvec()
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    back = rotations.rotvec_to_euler(ours, order)
    np.testing.assert_allclose(back, angles_deg, atol=1e-8)


def test_quaternions_match_scipy_including_half_turns():
    rng = np.random.default_rng(3)
    rotvecs = rng.normal(size=(300, 3))
    rotvecs[:5] = [[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [1e-12, 0, 0], [0, 0, 0]]
    ref = Rotation.from_rotvec(rotvecs)
    ours_q = rotations.rotvec_to_quat(rotvecs)
    ref_q = ref.as_quat()[:, [3, 0, 1, 2]]  # scipy is (x, y, z, w)
    sign = np.sign(np.sum(ours_q * ref_q, axis=1, keepdims=True))
    np.testing.assert_allclose(ours_q, sign * ref_q, atol=1e-12)
    matrices = ref.as_matrix()
    np.testing.assert_allclose(rotations.rotvec_to_matrix(rotvecs), matrices, atol=1e-12)
    from_matrix = rotations.matrix_to_quat(matrices)
    sign = np.sign(np.sum(from_matrix * ref_q, axis=1, keepdims=True))
    np.testing.assert_allclose(from_matrix, sign * ref_q, atol=1e-9)
    np.testing.assert_allclose(rotations.quat_to_matrix(from_matrix), matrices, atol=1e-9)
    # Rotation vectors have angle <= pi, like scipy's; at exactly pi either sign is right.
    back = rotations.matrix_to_rotvec(matrices)
    expected = Rotation.from_matrix(matrices).as_rotvec()
    half_turn = np.isclose(np.linalg.norm(expected, axis=1), np.pi)
    np.testing.assert_allclose(back[~half_turn], expected[~half_turn], atol=1e-9)
    np.testing.assert_allclose(np.abs(back[half_turn]), np.abs(expected[half_turn]), atol=1e-9)


def test_quat_multiply_composes_like_matrices():
    rng = np.random.default_rng(5)
    a, b = Rotation.random(50, random_state=rng), Rotation.random(50, random_state=rng)
    qa, qb = a.as_quat()[:, [3, 0, 1, 2]], b.as_quat()[:, [3, 0, 1, 2]]
    prod = rotations.quat_multiply(qa, qb)
    np.testing.assert_allclose(rotations.quat_to_matrix(prod), (a * b).as_matrix(), atol=1e-12)


def test_slerp_matches_scipy_slerp():
    from scipy.spatial.transform import Slerp

    rng = np.random.default_rng(11)
    key = Rotation.random(2, random_state=rng)
    t = np.linspace(0.0, 1.0, 17)
    ref = Slerp([0.0, 1.0], key)(t).as_matrix()
    q = key.as_quat()[:, [3, 0, 1, 2]]
    ours = rotations.slerp(np.tile(q[0], (17, 1)), np.tile(q[1], (17, 1)), t)
    np.testing.assert_allclose(rotations.quat_to_matrix(ours), ref, atol=1e-10)


def test_quarter_turn_about_y_maps_x_to_minus_z():
    m = rotations.rotvec_to_matrix(np.array([0.0, np.pi / 2, 0.0]))
    np.testing.assert_allclose(m @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], atol=1e-12)


def test_bad_order_is_rejected():
    with pytest.raises(ValueError, match="permutation"):
        rotations.euler_to_matrix(np.zeros(3), "XXY")
