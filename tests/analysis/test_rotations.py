"""Attitude representations: the seed's matrices, round trips everywhere, and the singularities."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.analysis import rotations as R

RNG = np.random.default_rng(20261213)
Q = R.normalize(RNG.normal(size=(2000, 4)))
A = R.quaternion_to_matrix(Q)


def test_seed_quaternion_matrix_is_the_active_rotation_that_maps_reference_into_body():
    # q for +90° about z turns the reference x axis into the body y axis
    q = R.axis_angle_to_quaternion([0, 0, 1], np.pi / 2)
    np.testing.assert_allclose(R.quaternion_to_matrix(q) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # and agrees with scipy's (scalar-last) active rotation matrices everywhere
    np.testing.assert_allclose(A, Rotation.from_quat(Q[:, [1, 2, 3, 0]]).as_matrix(), atol=1e-14)


def test_matrices_are_rotations_and_compose_like_quaternions():
    np.testing.assert_allclose(A @ np.swapaxes(A, -1, -2), np.broadcast_to(np.eye(3), A.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(A), 1.0, atol=1e-14)
    p = R.normalize(RNG.normal(size=(2000, 4)))
    np.testing.assert_allclose(R.quaternion_to_matrix(R.multiply(p, Q)), R.quaternion_to_matrix(p) @ A, atol=1e-14)
    np.testing.assert_allclose(R.quaternion_to_matrix(R.conjugate(Q)), np.swapaxes(A, -1, -2), atol=1e-14)
    v = RNG.normal(size=(2000, 3))
    np.testing.assert_allclose(R.rotate(Q, v), np.einsum("kij,kj->ki", A, v), atol=1e-13)


def test_matrix_to_quaternion_is_exact_at_every_angle_including_180_degrees():
    np.testing.assert_allclose(R.matrix_to_quaternion(A), Q, atol=1e-14)
    for axis in np.eye(3):
        q = R.axis_angle_to_quaternion(axis, np.pi)
        np.testing.assert_allclose(R.matrix_to_quaternion(R.quaternion_to_matrix(q)), q, atol=1e-15)
    assert R.matrix_to_quaternion(np.eye(3)).tolist() == [1.0, 0.0, 0.0, 0.0]


def test_seed_euler_matrix_is_roll_pitch_yaw_frame_rotations():
    angles = np.array([0.3, -1.2, 2.5])  # ϑ, ψ, φ
    theta, psi, phi = angles
    expected = R.frame_rotation(0, phi) @ R.frame_rotation(1, theta) @ R.frame_rotation(2, psi)
    np.testing.assert_allclose(R.euler321_to_matrix(angles), expected, atol=1e-15)
    # the seed's first row: [cϑcψ, cϑsψ, −sϑ]
    np.testing.assert_allclose(R.euler321_to_matrix(angles)[0],
                               [np.cos(theta) * np.cos(psi), np.cos(theta) * np.sin(psi), -np.sin(theta)])
    # scipy's intrinsic z-y-x sequence is the same attitude read body-to-reference
    scipy = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix().T
    np.testing.assert_allclose(R.euler321_to_matrix(angles), scipy, atol=1e-15)


def test_seed_yzy_matrix_and_its_quaternion():
    angles = np.array([0.4, 1.1, -0.8])  # ψ, α, φ
    psi, alpha, phi = angles
    m = R.euler_yzy_to_matrix(angles)
    np.testing.assert_allclose(m, R.frame_rotation(1, phi) @ R.frame_rotation(2, alpha) @ R.frame_rotation(1, psi),
                               atol=1e-15)
    assert m[1, 1] == pytest.approx(np.cos(alpha))
    q = R.euler_yzy_to_quaternion(angles)
    np.testing.assert_allclose(R.quaternion_to_matrix(q), m, atol=1e-15)
    # the seed's printed formula (all plus signs) is the conjugate: the transposed matrix
    seed = np.array([np.cos(alpha / 2) * np.cos((psi + phi) / 2), np.sin(alpha / 2) * np.sin((psi - phi) / 2),
                     np.cos(alpha / 2) * np.sin((psi + phi) / 2), np.sin(alpha / 2) * np.cos((psi - phi) / 2)])
    np.testing.assert_allclose(R.quaternion_to_matrix(seed), m.T, atol=1e-15)


@pytest.mark.parametrize("source", R.REPRESENTATIONS)
@pytest.mark.parametrize("target", R.REPRESENTATIONS)
def test_every_conversion_round_trips(source, target):
    value = R.convert(Q, "quaternion", source)
    there = R.convert(value, source, target)
    back = R.convert(there, target, "quaternion")
    assert np.all(R.angle_between(back, Q) < 1e-12)


def test_vectorised_over_any_leading_shape():
    q = Q[:24].reshape(2, 3, 4, 4)
    for name in R.REPRESENTATIONS:
        value = R.convert(q, "quaternion", name)
        assert value.shape[:3] == (2, 3, 4)
        np.testing.assert_allclose(R.convert(value, name, "quaternion").reshape(-1, 4), Q[:24], atol=1e-12)


@pytest.mark.parametrize("sign", [1, -1])
@pytest.mark.parametrize("offset", [0.0, 1e-15, 1e-13, 1e-10, 1e-7, 1e-4])
def test_euler321_at_and_near_gimbal_lock_reproduces_the_matrix(sign, offset):
    angles = np.column_stack([np.full(200, sign * (np.pi / 2 - offset)), RNG.uniform(-np.pi, np.pi, (200, 2))])
    m = R.euler321_to_matrix(angles)
    back = R.matrix_to_euler321(m)
    assert np.all(np.isfinite(back))
    np.testing.assert_allclose(R.euler321_to_matrix(back), m, atol=1e-12)
    if offset == 0.0:
        assert np.all(back[:, 1] == 0.0)  # documented: ψ := 0 at the lock, φ carries φ ∓ ψ
    if offset >= 1e-7:  # away from the lock the angles themselves come back
        np.testing.assert_allclose(back, angles, atol=1e-8)


@pytest.mark.parametrize("alpha", [0.0, 1e-14, 1e-9, np.pi - 1e-9, np.pi])
def test_yzy_at_and_near_its_singularities_reproduces_the_matrix(alpha):
    angles = np.column_stack([RNG.uniform(-np.pi, np.pi, 200), np.full(200, alpha), RNG.uniform(-np.pi, np.pi, 200)])
    m = R.euler_yzy_to_matrix(angles)
    back = R.matrix_to_euler_yzy(m)
    assert np.all(np.isfinite(back))
    np.testing.assert_allclose(R.euler_yzy_to_matrix(back), m, atol=1e-12)


def test_euler_angles_round_trip_away_from_the_lock():
    angles = np.column_stack([RNG.uniform(-1.5, 1.5, 500), RNG.uniform(-3.1, 3.1, (500, 2))])
    np.testing.assert_allclose(R.matrix_to_euler321(R.euler321_to_matrix(angles)), angles, atol=1e-12)
    yzy = np.column_stack([RNG.uniform(-3.1, 3.1, 500), RNG.uniform(0.05, 3.09, 500), RNG.uniform(-3.1, 3.1, 500)])
    np.testing.assert_allclose(R.matrix_to_euler_yzy(R.euler_yzy_to_matrix(yzy)), yzy, atol=1e-12)


@pytest.mark.parametrize("short_of_180_rad", [1e-3, 1e-8, 1e-12])
def test_gibbs_near_180_degrees_is_large_but_exact(short_of_180_rad):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    q = R.axis_angle_to_quaternion(axis, np.pi - short_of_180_rad)
    g = R.quaternion_to_gibbs(q)
    np.testing.assert_allclose(np.linalg.norm(g), np.tan((np.pi - short_of_180_rad) / 2), rtol=1e-6)
    assert R.angle_between(R.gibbs_to_quaternion(g), q) < 1e-15


def test_gibbs_at_180_degrees_raises_instead_of_nan():
    with pytest.raises(R.SingularRepresentationError, match="180"):
        R.quaternion_to_gibbs(np.array([[1.0, 0, 0, 0], [0.0, 0, 1, 0]]))
    with pytest.raises(R.SingularRepresentationError):
        R.gibbs_to_quaternion([np.inf, 0, 0])


def test_gibbs_composition_matches_quaternion_product():
    p, q = Q[:500], Q[500:1000]
    g = R.compose_gibbs(R.quaternion_to_gibbs(p), R.quaternion_to_gibbs(q))
    assert np.all(R.angle_between(R.gibbs_to_quaternion(g), R.multiply(p, q)) < 1e-12)


def test_rotation_vector_and_axis_angle_through_zero_and_180():
    for angle in [0.0, 1e-12, 1e-6, 1.0, np.pi - 1e-9, np.pi]:
        r = angle * np.array([0.0, 0.6, 0.8])
        q = R.rotvec_to_quaternion(r)
        np.testing.assert_allclose(np.linalg.norm(R.quaternion_to_rotvec(q)), angle, atol=1e-15)
        assert R.angle_between(q, R.axis_angle_to_quaternion([0, 0.6, 0.8], angle)) < 1e-15
    axis, angle = R.quaternion_to_axis_angle(np.array([1.0, 0, 0, 0]))
    assert axis.tolist() == [1.0, 0.0, 0.0] and angle == 0.0  # documented: +x at the identity
    np.testing.assert_allclose(R.quaternion_to_rotvec(Q), Rotation.from_quat(Q[:, [1, 2, 3, 0]]).as_rotvec(),
                               atol=1e-12)


def test_bad_input_is_named():
    with pytest.raises(R.SingularRepresentationError, match="not zero"):
        R.normalize([0, 0, 0, 0])
    with pytest.raises(ValueError, match="unknown representation"):
        R.convert(Q, "quaternion", "euler123")
    with pytest.raises(R.SingularRepresentationError, match="axis"):
        R.axis_angle_to_quaternion([0, 0, 0], 1.0)


def test_orthonormalize_restores_a_drifted_matrix():
    drifted = A[:100] + 1e-6 * RNG.normal(size=(100, 3, 3))
    fixed = R.orthonormalize(drifted)
    np.testing.assert_allclose(fixed @ np.swapaxes(fixed, -1, -2), np.broadcast_to(np.eye(3), (100, 3, 3)),
                               atol=1e-14)
    assert np.max(np.abs(fixed - A[:100])) < 1e-5


@pytest.mark.parametrize("representation", R.REPRESENTATIONS)
def test_composition_and_inversion_in_every_representation(representation):
    p, q = Q[:300], Q[300:600]
    a, b = R.convert(p, "quaternion", representation), R.convert(q, "quaternion", representation)
    composed = R.convert(R.compose(a, b, representation), representation, "quaternion")
    assert np.all(R.angle_between(composed, R.multiply(p, q)) < 1e-12)
    inverse = R.convert(R.invert(a, representation), representation, "quaternion")
    assert np.all(R.angle_between(inverse, R.conjugate(p)) < 1e-12)


def test_euler_kinematics_map_body_rates_to_angle_rates():
    from scipy.linalg import expm

    angles = np.array([0.4, -1.0, 2.2])
    w_dt = np.array([2e-7, -1e-7, 3e-7])  # a small body rotation
    skew = np.array([[0, -w_dt[2], w_dt[1]], [w_dt[2], 0, -w_dt[0]], [-w_dt[1], w_dt[0], 0]])
    moved = R.matrix_to_euler321(expm(-skew) @ R.euler321_to_matrix(angles))
    np.testing.assert_allclose(moved - angles, np.linalg.solve(R.euler321_kinematics(angles), w_dt), atol=1e-12)
    assert np.linalg.det(R.euler321_kinematics([np.pi / 2, 0.3, 0.1])) == pytest.approx(0.0, abs=1e-15)
