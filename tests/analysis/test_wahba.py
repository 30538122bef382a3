"""Wahba's problem: every solver against scipy, at and near 180°, degenerate input, honest covariance."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.analysis.rotations import matrix_to_quaternion, quaternion_to_matrix
from bench.analysis.wahba import WahbaError, solve

OPTIMAL = ("q-method", "quest", "svd")


def angle_rad(a, b):
    return np.linalg.norm(Rotation.from_matrix(np.swapaxes(a, -1, -2) @ b).as_rotvec(), axis=-1)


def scipy_solution(body, reference, weights=None):
    out = []
    for i in range(len(body)):
        b = body[i] / np.linalg.norm(body[i], axis=-1, keepdims=True)
        r = reference[i] / np.linalg.norm(reference[i], axis=-1, keepdims=True)
        rot, _ = Rotation.align_vectors(b, r, weights=None if weights is None else weights[i])
        out.append(rot.as_matrix())
    return np.array(out)


def epochs(rotations, n=3, noise=0.0, seed=0, min_separation_deg=10.0):
    """Random observations of each rotation. The first two vectors of an epoch are at least
    ``min_separation_deg`` apart: two nearly parallel vectors make the problem ill-conditioned for
    every solver (scipy's included), and the 1e-12 comparison would then measure the reference's error."""
    rng = np.random.default_rng(seed)
    reference = rng.normal(size=(len(rotations), n, 3)) * rng.uniform(0.5, 3.0, (len(rotations), n, 1))
    while True:
        u = reference[:, :2] / np.linalg.norm(reference[:, :2], axis=-1, keepdims=True)
        close = np.abs(np.einsum("ki,ki->k", u[:, 0], u[:, 1])) > np.cos(np.radians(min_separation_deg))
        if not np.any(close):
            break
        reference[close, 1] = rng.normal(size=(int(close.sum()), 3))
    body = np.einsum("kij,knj->kni", rotations.as_matrix(), reference)
    return body + noise * rng.normal(size=body.shape), reference


def test_the_seeds_attitude_matrix_is_scipys_active_rotation():
    q = np.array([0.3, -0.5, 0.1, 0.8])
    expected = Rotation.from_quat(q / np.linalg.norm(q), scalar_first=True).as_matrix()
    assert quaternion_to_matrix(q) == pytest.approx(expected, abs=1e-15)
    assert matrix_to_quaternion(expected) == pytest.approx(q / np.linalg.norm(q), abs=1e-15)


@pytest.mark.parametrize("method", OPTIMAL)
@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_agreement_with_scipy_on_random_cases(method, noise):
    rots = Rotation.random(500, random_state=1)
    body, reference = epochs(rots, n=4, noise=noise, seed=2)
    weights = np.random.default_rng(3).uniform(0.2, 2.0, (500, 4))
    sol = solve(body, reference, weights, method=method)
    assert np.max(angle_rad(sol.matrix, scipy_solution(body, reference, weights))) < 1e-12
    assert np.all(sol.valid) and sol.quaternion.shape == (500, 4) and np.all(sol.quaternion[:, 0] >= 0)


@pytest.mark.parametrize("method", OPTIMAL)
@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_rotations_within_a_tenth_of_a_degree_of_180(method, noise):
    rng = np.random.default_rng(4)
    axes = rng.normal(size=(1000, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rots = Rotation.from_rotvec(axes * (np.pi - rng.uniform(0, np.radians(0.1), (1000, 1))))
    body, reference = epochs(rots, n=2, noise=noise, seed=5)
    sol = solve(body, reference, method=method)
    assert np.max(angle_rad(sol.matrix, scipy_solution(body, reference))) < 1e-12


@pytest.mark.parametrize("method", OPTIMAL)
def test_exact_180_degree_rotations(method):
    axes = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -2, 3], [0.3, 0.4, -0.2]], float)
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rots = Rotation.from_rotvec(axes * np.pi)
    body, reference = epochs(rots, n=3, seed=6)
    sol = solve(body, reference, method=method)
    assert np.max(angle_rad(sol.matrix, rots.as_matrix())) < 1e-12
    assert np.max(sol.loss) < 1e-20


def test_triad_keeps_its_first_observation_exactly_and_is_exact_without_noise():
    rots = Rotation.random(100, random_state=7)
    body, reference = epochs(rots, n=2, seed=8)
    assert np.max(angle_rad(solve(body, reference, method="triad").matrix, rots.as_matrix())) < 1e-12
    noisy = body + np.random.default_rng(9).normal(0, 0.02, body.shape)
    sol = solve(noisy, reference, method="triad")
    first_b = noisy[:, 0] / np.linalg.norm(noisy[:, 0], axis=-1, keepdims=True)
    first_r = reference[:, 0] / np.linalg.norm(reference[:, 0], axis=-1, keepdims=True)
    assert np.einsum("kij,kj->ki", sol.matrix, first_r) == pytest.approx(first_b, abs=1e-12)
    # not optimal: its loss is never below the optimal one
    assert np.all(sol.loss >= solve(noisy, reference, method="svd").loss - 1e-12)


def test_the_seeds_matrix_b_gives_the_same_quaternion_at_its_smallest_eigenvalue():
    rot = Rotation.from_rotvec([0.4, -1.1, 0.7])
    body, reference = epochs(Rotation.concatenate([rot]), n=3, noise=0.01, seed=10)
    U1 = body[0] / np.linalg.norm(body[0], axis=1, keepdims=True)  # body frame
    U2 = reference[0] / np.linalg.norm(reference[0], axis=1, keepdims=True)  # reference frame
    B = np.zeros((4, 4))
    for u1, u2 in zip(U1, U2, strict=True):  # eq. (2.2), scalar part last
        c = np.cross(u1, u2)
        B[:3, :3] += np.eye(3) * (u1 @ u2) - np.outer(u2, u1) - np.outer(u1, u2)
        B[:3, 3] -= c
        B[3, :3] -= c
        B[3, 3] -= u1 @ u2
    values, vectors = np.linalg.eigh(B)
    q_seed = vectors[:, 0]  # smallest eigenvalue
    q_seed = np.concatenate([[q_seed[3]], q_seed[:3]])
    q_seed *= np.sign(q_seed[0])
    # the seed's vector part has the opposite orientation (its matrix maps body to reference)
    ours = solve(body[0], reference[0], method="q-method").quaternion
    assert np.abs(ours[0]) == pytest.approx(np.abs(q_seed[0]), abs=1e-12)
    assert np.abs(ours[1:]) == pytest.approx(np.abs(q_seed[1:]), abs=1e-12)


@pytest.mark.parametrize("body, reference, weights, words", [
    ([[1, 0, 0], [2, 0, 0]], [[0, 1, 0], [0, 3, 0]], None, "parallel"),
    ([[1, 0, 0]], [[0, 1, 0]], None, "at least two"),
    ([[1, 0, 0], [0, 1, 0]], [[0, 1, 0], [1, 0, 0]], [0.0, 0.0], "fewer than two carry weight"),
    ([[1, 0, 0], [0, 1, 0]], [[0, 1, 0], [1, 0, 0]], [1.0, 0.0], "fewer than two carry weight"),
    ([[1, 0, 0], [0, 0, 0]], [[0, 1, 0], [1, 0, 0]], None, "non-zero"),
    ([[1, 0, 0], [0, 1, 0]], [[0, 1, 0], [1, 0, 0]], [1.0, -1.0], "not negative"),
])
def test_degenerate_input_is_a_clear_error(body, reference, weights, words):
    with pytest.raises(WahbaError, match=words):
        solve(body, reference, weights)


def test_a_batch_marks_its_degenerate_epochs_instead_of_raising():
    body = np.array([[[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 0, 0]]], float)
    reference = np.array([[[0, 1, 0], [1, 0, 0]], [[0, 1, 0], [0, 1, 0]]], float)
    sol = solve(body, reference)
    assert sol.valid.tolist() == [True, False]
    assert np.all(np.isfinite(sol.quaternion[0])) and np.all(np.isnan(sol.quaternion[1]))


def test_the_covariance_is_honest():
    rng = np.random.default_rng(11)
    k, n = 4000, 3
    rots = Rotation.random(k, random_state=12)
    sigmas = np.array([0.002, 0.005, 0.01])  # rad, per observation
    reference = rng.normal(size=(k, n, 3))
    reference /= np.linalg.norm(reference, axis=-1, keepdims=True)
    true_b = np.einsum("kij,knj->kni", rots.as_matrix(), reference)
    # small-angle noise perpendicular to each body vector
    noise = rng.normal(size=(k, n, 3)) * sigmas[None, :, None]
    noise -= np.einsum("kni,kni->kn", noise, true_b)[..., None] * true_b
    sol = solve(true_b + noise, reference, 1.0 / sigmas ** 2)
    err = Rotation.from_matrix(sol.matrix @ np.swapaxes(rots.as_matrix(), -1, -2)).as_rotvec()  # body frame
    nees = np.einsum("ki,kij,kj->k", err, np.linalg.inv(sol.covariance), err)
    assert nees.mean() == pytest.approx(3.0, rel=0.10)


def test_the_symmetric_4x4_adjugate_is_det_times_inverse():
    from bench.analysis.wahba import _adjugate4_symmetric

    rng = np.random.default_rng(21)
    m = rng.normal(size=(50, 4, 4))
    m = m + np.swapaxes(m, -1, -2)
    adj = np.moveaxis(_adjugate4_symmetric(np.moveaxis(m, 0, -1)), -1, 0)
    expected = np.linalg.det(m)[:, None, None] * np.linalg.inv(m)
    np.testing.assert_allclose(adj, expected, atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("separation_deg", [1.0, 0.1])
def test_nearly_parallel_pairs_agree_between_the_optimal_solvers(separation_deg):
    # ill-conditioned for everyone: the solvers agree with each other to the problem's conditioning
    rng = np.random.default_rng(22)
    rots = Rotation.random(300, random_state=23)
    r1 = rng.normal(size=(300, 3))
    r1 /= np.linalg.norm(r1, axis=1, keepdims=True)
    axis = np.cross(r1, rng.normal(size=(300, 3)))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    r2 = Rotation.from_rotvec(axis * np.radians(separation_deg)).apply(r1)
    reference = np.stack([r1, r2], axis=1)
    body = np.einsum("kij,knj->kni", rots.as_matrix(), reference)
    solutions = {m: solve(body, reference, method=m).matrix for m in OPTIMAL}
    bound = 1e-12 / np.sin(np.radians(separation_deg)) ** 2
    for m in OPTIMAL:
        assert np.max(angle_rad(solutions[m], rots.as_matrix())) < bound, m


def test_quest_and_svd_agree_with_scipy_on_weighted_noisy_batches_of_any_shape():
    rots = Rotation.random(60, random_state=24)
    body, reference = epochs(rots, n=5, noise=0.05, seed=25)
    weights = np.random.default_rng(26).uniform(0.1, 5.0, (60, 5))
    expected = scipy_solution(body, reference, weights)
    for method in ("quest", "svd"):
        sol = solve(body.reshape(5, 12, 5, 3), reference.reshape(5, 12, 5, 3), weights.reshape(5, 12, 5), method)
        assert sol.quaternion.shape == (5, 12, 4) and sol.covariance.shape == (5, 12, 3, 3)
        assert np.max(angle_rad(sol.matrix.reshape(60, 3, 3), expected)) < 1e-12


def test_in_a_batch_a_dropped_out_observation_only_loses_its_weight():
    rots = Rotation.random(3, random_state=27)
    body, reference = epochs(rots, n=3, seed=28)
    body[0, 2] = 0.0  # epoch 0: its third vector is missing, two remain
    body[1, 1] = np.nan  # epoch 1: likewise
    body[2, 0] = body[2, 1] = 0.0  # epoch 2: only one vector left
    sol = solve(body, reference)
    assert sol.valid.tolist() == [True, True, False]
    assert np.max(angle_rad(sol.matrix[:2], rots.as_matrix()[:2])) < 1e-12
    assert np.all(np.isnan(sol.quaternion[2]))


def test_the_jacobi_eigenvalues_of_symmetric_4x4_match_lapack_including_repeated_and_diagonal_ones():
    from bench.analysis.wahba import _jacobi_eigenvalues

    rng = np.random.default_rng(29)
    m = rng.normal(size=(200, 4, 4))
    m = m + np.swapaxes(m, -1, -2)
    m[0] = np.diag([3.0, -1.0, 2.0, 0.5])  # already diagonal: nothing to rotate
    m[1] = np.eye(4) * 2.0  # one eigenvalue four times
    q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    m[2] = q @ np.diag([1.0, 1.0, -2.0, 5.0]) @ q.T  # a repeated pair, rotated
    values = np.sort(np.moveaxis(_jacobi_eigenvalues(np.moveaxis(m, 0, -1)), 0, -1), axis=-1)
    np.testing.assert_allclose(values, np.linalg.eigvalsh(m), atol=1e-12 * np.abs(m).max())
