"""The multiplicative EKF: its pieces against exact answers, and its consistency checked by Monte Carlo."""

import numpy as np
import pytest
from scipy.linalg import expm

from bench.analysis import rotations
from bench.analysis.mekf import GyroNoise, MultiplicativeEKF, _skew
from bench.simulation.attitude_study import StudyOptions, run
from bench.simulation.statistics import nees_band

DEG = np.pi / 180
QUIET = GyroNoise(1e-6, 1e-9)


def filter_at(q, P=None, bias=0.0):
    return MultiplicativeEKF(q, bias, np.eye(6) * 1e-4 if P is None else P, QUIET)


def test_propagation_turns_reference_vectors_the_other_way_in_the_body():
    # a body spinning at +10°/s about its z axis sees a fixed reference x axis turn by −10°/s
    ekf = filter_at([1.0, 0, 0, 0])
    for _ in range(90):
        ekf.propagate([0, 0, 10 * DEG], 0.1)
    np.testing.assert_allclose(rotations.rotate(ekf.quaternion, [1.0, 0, 0]), [0, -1, 0], atol=1e-12)


def test_closed_form_transition_matrix_is_the_exponential_of_the_error_dynamics():
    w = np.array([0.3, -0.5, 0.8])
    dt = 0.7
    F = np.zeros((6, 6))
    F[:3, :3] = -_skew(w)
    F[:3, 3:] = np.eye(3)
    ekf = MultiplicativeEKF([1.0, 0, 0, 0], 0.0, np.zeros((6, 6)), GyroNoise(0.0, 0.0))
    P0 = np.diag([1.0, 2, 3, 4, 5, 6])
    ekf.covariance = P0.copy()
    ekf.propagate(w, dt)
    phi = expm(F * dt)
    np.testing.assert_allclose(ekf.covariance, phi @ P0 @ phi.T, rtol=1e-12, atol=1e-12)


def test_the_gyro_setting_comes_from_the_datasheet_sigma_per_sample():
    g = GyroNoise.from_sample_sigma(0.005 * DEG, 0.1, 1e-6)
    ekf = MultiplicativeEKF([1.0, 0, 0, 0], 0.0, np.zeros((6, 6)), g)
    ekf.propagate([0, 0, 0], 0.1)
    # one step adds the variance of one sample's angle error: (σ Δt)²
    assert ekf.covariance[0, 0] == pytest.approx((0.005 * DEG * 0.1) ** 2, rel=1e-6)


def test_a_vector_update_informs_only_the_axes_perpendicular_to_the_vector():
    ekf = filter_at([1.0, 0, 0, 0])
    ekf.update_vector([0, 0, 1.0], [0, 0, 1.0], 1e-3)
    sigma = ekf.sigma()
    assert sigma[0] < 2e-3 and sigma[1] < 2e-3  # x and y tilt observed
    assert sigma[2] == pytest.approx(1e-2, rel=1e-9)  # rotation about the vector itself is not


def test_a_vector_update_pulls_the_attitude_toward_the_measurement():
    truth = rotations.axis_angle_to_quaternion([1, 0, 0], 0.01)
    ekf = filter_at([1.0, 0, 0, 0], P=np.diag([1e-2] * 3 + [1e-8] * 3))
    for r in ([0, 1.0, 0], [0, 0, 1.0]):
        ekf.update_vector(rotations.rotate(truth, r), r, 1e-6)
    assert rotations.angle_between(ekf.quaternion, truth) < 1e-7


def test_a_star_tracker_quaternion_fixes_all_three_axes():
    truth = rotations.rotvec_to_quaternion([0.002, -0.001, 0.003])
    ekf = filter_at([1.0, 0, 0, 0], P=np.diag([1e-4] * 3 + [1e-10] * 3))
    ekf.update_quaternion(truth, 1e-6)
    assert rotations.angle_between(ekf.quaternion, truth) < 1e-8
    assert np.all(ekf.sigma()[:3] < 2e-6)


def test_the_start_from_quest_carries_the_quest_covariance():
    truth = rotations.normalize([0.3, 0.1, -0.5, 0.8])
    ref = np.array([[1.0, 0, 0], [0, 0.6, 0.8]])
    body = rotations.rotate(truth, ref)
    ekf = MultiplicativeEKF.from_quest(body, ref, np.array([1e-3, 1e-2]), QUIET, bias_sigma_rad_s=1e-3)
    assert rotations.angle_between(ekf.quaternion, truth) < 1e-12
    info = 1e6 * (np.eye(3) - np.outer(body[0], body[0])) + 1e4 * (np.eye(3) - np.outer(body[1], body[1]))
    np.testing.assert_allclose(ekf.covariance[:3, :3], np.linalg.inv(info), rtol=1e-9)
    np.testing.assert_allclose(ekf.covariance[3:, 3:], np.eye(3) * 1e-6)


def test_a_batch_of_filters_is_independent_members():
    q = rotations.normalize(np.random.default_rng(1).normal(size=(5, 4)))
    batch = MultiplicativeEKF(q, 0.0, np.eye(6) * 1e-4, QUIET)
    batch.propagate(np.tile([0.1, 0.2, -0.1], (5, 1)), 0.1)
    single = MultiplicativeEKF(q[3], 0.0, np.eye(6) * 1e-4, QUIET)
    single.propagate([0.1, 0.2, -0.1], 0.1)
    np.testing.assert_allclose(batch.quaternion[3], single.quaternion, atol=1e-15)
    np.testing.assert_allclose(batch.covariance[3], single.covariance, atol=1e-18)


@pytest.mark.parametrize("suite", ["tabletsat", "tabletsat-no-star-tracker"])
def test_fifty_monte_carlo_runs_keep_the_average_nees_in_the_95_percent_band(suite):
    study = run(StudyOptions(duration_s=200, suite=suite, runs=50, seed=7))
    anees = study.nees().mean(axis=0)  # over the 50 runs, per time step
    lo, hi = nees_band(50)
    inside = np.mean((anees >= lo) & (anees <= hi))
    # 95 % of steps expected inside; neighbouring steps share most of their errors, so the fraction of
    # one Monte Carlo set scatters: below 85 % would be a real inconsistency
    assert inside >= 0.85, f"only {100 * inside:.0f} % of steps inside [{lo:.2f}, {hi:.2f}]"
    assert lo <= anees.mean() <= hi
    # the gyro bias is learnt: its error ends well inside the initial spread
    assert np.sqrt(np.mean(study.bias_error_rad_s()[:, -1] ** 2)) < 0.2 * study.suite.gyro_bias_sigma_rad_s


def test_a_filter_told_the_gyro_is_ten_times_better_than_it_is_fails_the_consistency_check():
    study = run(StudyOptions(duration_s=200, suite="tabletsat-no-star-tracker", runs=50, seed=7,
                             filter_gyro_noise_scale=0.1))
    lo, hi = nees_band(50)
    assert study.nees().mean() > hi
