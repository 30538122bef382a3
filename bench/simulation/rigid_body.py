"""Torque-free rigid-body motion: Euler's equations and the attitude kinematics, integrated by RK4.

The attitude maps reference (inertial) vectors into the body frame, v_body = A(q) v_ref, so with body
rates ω (rad/s, body frame) Ȧ = −[ω×] A, i.e. q̇ = ½ [0, −ω] ⊗ q. Euler: J ω̇ = −ω × (J ω).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.analysis import rotations


@dataclass(frozen=True)
class RigidBody:
    inertia_kg_m2: np.ndarray  # (3, 3), body frame, symmetric positive definite

    def __post_init__(self) -> None:
        J = np.asarray(self.inertia_kg_m2, dtype=float)
        if J.shape != (3, 3) or not np.allclose(J, J.T) or np.any(np.linalg.eigvalsh(J) <= 0):
            raise ValueError("the inertia tensor must be a symmetric positive-definite 3×3 matrix (kg·m²)")
        object.__setattr__(self, "inertia_kg_m2", J)
        object.__setattr__(self, "_inverse", np.linalg.inv(J))

    def _derivative(self, q: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J = self.inertia_kg_m2
        w_dot = self._inverse @ (-np.cross(w, J @ w))
        q_dot = 0.5 * rotations.multiply(np.concatenate([[0.0], -w]), q)
        return q_dot, w_dot

    def step(self, q: np.ndarray, w_rad_s: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """One RK4 step of (q, ω)."""
        k1q, k1w = self._derivative(q, w_rad_s)
        k2q, k2w = self._derivative(q + dt_s / 2 * k1q, w_rad_s + dt_s / 2 * k1w)
        k3q, k3w = self._derivative(q + dt_s / 2 * k2q, w_rad_s + dt_s / 2 * k2w)
        k4q, k4w = self._derivative(q + dt_s * k3q, w_rad_s + dt_s * k3w)
        q = q + dt_s / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w_rad_s + dt_s / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        return q / np.linalg.norm(q), w

    def angular_momentum_ref(self, q: np.ndarray, w_rad_s: np.ndarray) -> np.ndarray:
        """H in the reference frame, constant for torque-free motion (a check on the integration)."""
        return rotations.quaternion_to_matrix(q).T @ (self.inertia_kg_m2 @ w_rad_s)

    def kinetic_energy_j(self, w_rad_s: np.ndarray) -> float:
        return float(0.5 * w_rad_s @ self.inertia_kg_m2 @ w_rad_s)


def trajectory(body: RigidBody, q0: np.ndarray, w0_rad_s: np.ndarray, duration_s: float, step_s: float,
               substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Truth at the sample times k·step_s: (t (K,), q (K, 4), ω (K, 3)) and the mean body rate over each
    interval (K−1, 3), which is what a rate-integrating gyro reports for it. The mean rate is the
    rotation vector of the interval's attitude change divided by its length, so propagating with it
    reproduces the truth exactly."""
    count = int(round(duration_s / step_s)) + 1
    t = np.arange(count) * step_s
    qs = np.empty((count, 4))
    ws = np.empty((count, 3))
    q, w = rotations.normalize(q0), np.asarray(w0_rad_s, dtype=float)
    qs[0], ws[0] = q, w
    h = step_s / substeps
    for k in range(1, count):
        for _ in range(substeps):
            q, w = body.step(q, w, h)
        qs[k], ws[k] = q, w
    # A_{k+1} = exp(−[ω̄×] Δt) A_k  ⇒  ω̄ = −rotvec(q_{k+1} ⊗ q_k*) / Δt
    delta = rotations.multiply(qs[1:], rotations.conjugate(qs[:-1]))
    mean_rate = -rotations.quaternion_to_rotvec(delta) / step_s
    return t, rotations.normalize(qs), ws, mean_rate
