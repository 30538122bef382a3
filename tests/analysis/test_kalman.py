"""The seed's linear Kalman filter on systems whose answer is known in closed form."""

import numpy as np
import pytest

from bench.analysis.kalman import LinearKalmanFilter, discretize


def test_a_constant_measured_in_noise_gives_the_running_weighted_mean():
    # F = 0, Q = 0, H = 1: P_k = P0 R / (R + k P0), x̂_k = (x0 R/P0 + Σ z) / (R/P0 + k)
    rng = np.random.default_rng(1)
    p0, r, x0 = 4.0, 0.25, 10.0
    z = 3.0 + rng.normal(0, np.sqrt(r), 40)
    kf = LinearKalmanFilter([x0], [[p0]])
    for k, zk in enumerate(z, start=1):
        kf.predict(np.zeros((1, 1)), np.zeros((1, 1)), 0.1)
        kf.update([zk], [[1.0]], [[r]])
        assert kf.P[0, 0] == pytest.approx(p0 * r / (r + k * p0), rel=1e-12)
        assert kf.x[0] == pytest.approx((x0 * r / p0 + z[:k].sum()) / (r / p0 + k), rel=1e-12)


def test_van_loan_discretisation_of_a_double_integrator():
    # position-velocity with white acceleration noise q: Q_d = q [[dt³/3, dt²/2], [dt²/2, dt]]
    dt, q = 0.3, 2.0
    phi, qd = discretize([[0, 1], [0, 0]], [[0, 0], [0, q]], dt)
    np.testing.assert_allclose(phi, [[1, dt], [0, 1]], atol=1e-15)
    np.testing.assert_allclose(qd, q * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]]), rtol=1e-12)


def test_a_random_walk_reaches_the_closed_form_steady_state():
    # x_k = x_{k-1} + w (variance q), z = x + v (variance r): P⁻∞ = (q + √(q² + 4qr)) / 2
    q, r = 0.01, 1.0
    kf = LinearKalmanFilter([0.0], [[100.0]])
    for _ in range(500):
        kf.predict_discrete([[1.0]], [[q]])
        p_prior = kf.P[0, 0]
        kf.update([0.0], [[1.0]], [[r]])
    assert p_prior == pytest.approx((q + np.sqrt(q * q + 4 * q * r)) / 2, rel=1e-12)
    assert kf.P[0, 0] == pytest.approx(p_prior * r / (p_prior + r), rel=1e-12)


def test_the_update_matches_the_seeds_gain_form_and_joseph_agrees_at_the_optimal_gain():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(4, 4))
    P = a @ a.T + np.eye(4)
    H = rng.normal(size=(2, 4))
    R = np.diag([0.3, 0.5])
    x, z = rng.normal(size=4), rng.normal(size=2)
    plain, joseph = LinearKalmanFilter(x, P), LinearKalmanFilter(x, P, joseph=True)
    plain.update(z, H, R)
    joseph.update(z, H, R)
    gain = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(plain.x, (np.eye(4) - gain @ H) @ x + gain @ z, atol=1e-12)
    np.testing.assert_allclose(plain.P, (np.eye(4) - gain @ H) @ P, atol=1e-12)
    np.testing.assert_allclose(joseph.P, plain.P, atol=1e-12)
    assert np.allclose(joseph.P, joseph.P.T, atol=0)


def test_filter_errors_match_its_covariance_on_a_tracked_oscillator():
    # a damped oscillator driven by noise, position measured: over many runs the error variance is P
    F = np.array([[0, 1], [-4.0, -0.4]])
    Q = np.diag([0.0, 0.5])
    dt, steps, runs = 0.05, 100, 300
    phi, qd = discretize(F, Q, dt)
    rng = np.random.default_rng(3)
    chol = np.linalg.cholesky(qd)
    nees = []
    for _ in range(runs):
        x = rng.normal(0, 1, 2)
        kf = LinearKalmanFilter([0, 0], np.eye(2), joseph=True)
        for _ in range(steps):
            x = phi @ x + chol @ rng.normal(size=2)
            kf.predict_discrete(phi, qd)
            kf.update([x[0] + rng.normal(0, 0.1)], [[1, 0]], [[0.01]])
        e = x - kf.x
        nees.append(e @ np.linalg.solve(kf.P, e))
    assert np.mean(nees) == pytest.approx(2.0, rel=0.15)


def test_a_covariance_of_the_wrong_size_is_named():
    with pytest.raises(ValueError, match="P must be 2×2"):
        LinearKalmanFilter([0, 0], np.eye(3))


def test_the_prediction_integrates_the_seeds_covariance_equation():
    # Ṗ = F P + P Fᵀ + Q and ẋ = F x, integrated by small RK4 steps, land where the filter's prediction does
    F = np.array([[0.0, 1.0, 0.0], [-2.0, -0.3, 1.0], [0.0, 0.0, -0.5]])
    Q = np.diag([0.01, 0.2, 0.05])
    x0, P0 = np.array([1.0, -0.5, 2.0]), np.diag([0.3, 0.1, 0.2])
    dt, steps = 0.8, 4000
    x, P = x0.copy(), P0.copy()
    h = dt / steps

    def pdot(P):
        return F @ P + P @ F.T + Q

    for _ in range(steps):
        k1, k2 = pdot(P), pdot(P + h / 2 * pdot(P))
        k3 = pdot(P + h / 2 * k2)
        k4 = pdot(P + h * k3)
        P = P + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        x = x + h * F @ (x + h / 2 * F @ (x + h / 3 * F @ (x + h / 4 * F @ x)))  # Taylor to 4th order
    kf = LinearKalmanFilter(x0, P0)
    kf.predict(F, Q, dt)
    np.testing.assert_allclose(kf.P, P, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(kf.x, x, rtol=1e-9)
