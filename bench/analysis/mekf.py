"""Multiplicative extended Kalman filter for attitude and gyro bias (seed sections 3.4 and 4).

State: the attitude quaternion q (reference → body, v_body = A(q) · v_ref, scalar first) and the gyro
bias β (rad/s, body frame). The filter's error state is six numbers, δx = [δθ, δβ], with

    A_true = exp([δθ×]) · A(q̂),  i.e.  q_true = δq(δθ) ⊗ q̂,   β_true = β̂ + δβ,

so δθ is a small rotation in the body frame (the same frame as the Wahba covariance). Keeping the
quaternion outside the covariance and the error three-dimensional is what makes the filter
"multiplicative": the unit-norm constraint is never linearised.

Gyro model: ω_meas = ω_true + β + η_v, β̇ = η_u, with η_v white of density σ_v (rad/s/√Hz) and η_u of
density σ_u (rad/s/√s). With Ȧ = −[ω×] A (body rates), the error obeys

    δθ̇ = −[ω̂×] δθ + δβ + η_v,  δβ̇ = η_u,   ω̂ = ω_meas − β̂,

whose transition matrix over a step with constant ω̂ is used in closed form. Vector observations
b = A r + v (sun direction, magnetic field, in any unit, σ in that unit per axis) have
H = [−[b̂×], 0] with b̂ = A(q̂) r; the component of the residual along b̂ (length errors) is ignored by
construction, as in Shuster's QUEST measurement model. A star tracker's quaternion q_m = δq(v) ⊗ q_true
gives the residual rotvec(q_m ⊗ q̂*) with H = [I, 0]. Covariance updates use the Joseph form.

The seed's three problems are answered here:
- the initial approximation: :meth:`MultiplicativeEKF.from_quest` starts from the QUEST solution of the
  first vector pair and its covariance;
- linearisation: the error state is small by construction (it is reset into q̂ and β̂ at every update);
- setting: :class:`GyroNoise` and the measurement σ are derived from the sensors' datasheet figures, not
  tuned (:meth:`GyroNoise.from_sample_sigma`).

All of it works on a batch of independent filters (leading shape ``(...)``), so a Monte Carlo study runs
as one filter of many members.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.analysis import rotations, wahba


@dataclass(frozen=True)
class GyroNoise:
    rate_density_rad_s_sqrt_hz: float  # σ_v: angle random walk
    bias_walk_rad_s_sqrt_s: float  # σ_u: rate random walk of the bias

    @classmethod
    def from_sample_sigma(cls, sample_sigma_rad_s: float, sample_interval_s: float,
                          bias_walk_rad_s_sqrt_s: float) -> GyroNoise:
        """From a datasheet σ per sample (white, e.g. TabletSat's 0.005 °/s) at the given sample interval:
        σ_v = σ·√Δt, so that the angle error a step adds, σ_v²·Δt, is (σ·Δt)²."""
        return cls(sample_sigma_rad_s * np.sqrt(sample_interval_s), bias_walk_rad_s_sqrt_s)


def _skew(v: np.ndarray) -> np.ndarray:
    """[v×] (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _inverse_sym3(m: np.ndarray) -> np.ndarray:
    a, b, c = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    d, e, f = m[..., 1, 1], m[..., 1, 2], m[..., 2, 2]
    adj = np.stack([np.stack([d * f - e * e, c * e - b * f, b * e - c * d], -1),
                    np.stack([c * e - b * f, a * f - c * c, b * c - a * e], -1),
                    np.stack([b * e - c * d, b * c - a * e, a * d - b * b], -1)], -2)
    det = a * adj[..., 0, 0] + b * adj[..., 1, 0] + c * adj[..., 2, 0]
    return adj / det[..., None, None]


class MultiplicativeEKF:
    """Attitude-and-bias MEKF; ``quaternion`` (..., 4), ``bias_rad_s`` (..., 3), ``covariance`` (..., 6, 6)."""

    def __init__(self, quaternion: np.ndarray, bias_rad_s: np.ndarray, covariance: np.ndarray, gyro: GyroNoise):
        self.quaternion = rotations.normalize(quaternion)
        shape = self.quaternion.shape[:-1]
        self.bias_rad_s = np.broadcast_to(np.asarray(bias_rad_s, dtype=float), shape + (3,)).copy()
        self.covariance = np.broadcast_to(np.asarray(covariance, dtype=float), shape + (6, 6)).copy()
        self.gyro = gyro
        self.rate_rad_s = np.zeros(shape + (3,))  # ω̂ of the last propagation

    @classmethod
    def from_quest(cls, body: np.ndarray, reference: np.ndarray, sigmas: np.ndarray, gyro: GyroNoise,
                   bias_sigma_rad_s: float, bias_rad_s: np.ndarray | float = 0.0) -> MultiplicativeEKF:
        """Start from QUEST on the first observations (..., n, 3), σ per observation (..., n) in the
        observations' own units divided by their length, i.e. as angles in rad."""
        solution = wahba.solve(body, reference, 1.0 / np.square(sigmas), method="quest")
        if not np.all(solution.valid):
            raise wahba.WahbaError("the first observations do not determine an attitude to start the filter from")
        shape = solution.quaternion.shape[:-1]
        P = np.zeros(shape + (6, 6))
        P[..., :3, :3] = solution.covariance
        P[..., 3:, 3:] = np.eye(3) * bias_sigma_rad_s ** 2
        return cls(solution.quaternion, bias_rad_s, P, gyro)

    # ------------------------------------------------------------------------------------ prediction

    def propagate(self, gyro_rad_s: np.ndarray, dt_s: float) -> None:
        """Propagate over dt_s with the gyro's mean rate over the step (body frame, rad/s)."""
        w = np.asarray(gyro_rad_s, dtype=float) - self.bias_rad_s
        self.rate_rad_s = w
        self.quaternion = rotations.normalize(rotations.multiply(rotations.rotvec_to_quaternion(-w * dt_s),
                                                                 self.quaternion))
        rate = np.linalg.norm(w, axis=-1)[..., None, None]
        theta = rate * dt_s
        small = theta < 1e-4
        safe = np.where(small, 1.0, rate)
        # series of sin θ/ω, (1 − cos θ)/ω², (θ − sin θ)/ω³ below 1e-4 rad per step
        s1 = np.where(small, dt_s * (1 - theta ** 2 / 6), np.sin(theta) / safe)
        s2 = np.where(small, dt_s ** 2 / 2 * (1 - theta ** 2 / 12), (1 - np.cos(theta)) / safe ** 2)
        s3 = np.where(small, dt_s ** 3 / 6 * (1 - theta ** 2 / 20), (theta - np.sin(theta)) / safe ** 3)
        K = _skew(w)
        K2 = K @ K
        eye = np.eye(3)
        phi = np.zeros(w.shape[:-1] + (6, 6))
        phi[..., :3, :3] = eye - s1 * K + s2 * K2
        phi[..., :3, 3:] = eye * dt_s - s2 * K + s3 * K2
        phi[..., 3:, 3:] = eye
        sv2 = self.gyro.rate_density_rad_s_sqrt_hz ** 2
        su2 = self.gyro.bias_walk_rad_s_sqrt_s ** 2
        Q = np.zeros((6, 6))
        Q[:3, :3] = eye * (sv2 * dt_s + su2 * dt_s ** 3 / 3)
        Q[:3, 3:] = Q[3:, :3] = eye * (su2 * dt_s ** 2 / 2)
        Q[3:, 3:] = eye * (su2 * dt_s)
        P = phi @ self.covariance @ np.swapaxes(phi, -1, -2) + Q
        self.covariance = (P + np.swapaxes(P, -1, -2)) / 2

    # -------------------------------------------------------------------------------------- updates

    def _correct(self, residual: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Joseph-form update with the residual (..., m); returns the normalised innovation squared."""
        P = self.covariance
        PHt = P @ np.swapaxes(H, -1, -2)
        S = H @ PHt + R
        S_inv = _inverse_sym3(S) if S.shape[-1] == 3 else np.linalg.inv(S)
        gain = PHt @ S_inv
        dx = np.einsum("...ij,...j->...i", gain, residual)
        ikh = np.eye(6) - gain @ H
        P = ikh @ P @ np.swapaxes(ikh, -1, -2) + gain @ R @ np.swapaxes(gain, -1, -2)
        self.covariance = (P + np.swapaxes(P, -1, -2)) / 2
        self.quaternion = rotations.normalize(rotations.multiply(rotations.rotvec_to_quaternion(dx[..., :3]),
                                                                 self.quaternion))
        self.bias_rad_s = self.bias_rad_s + dx[..., 3:]
        return np.einsum("...i,...ij,...j->...", residual, S_inv, residual)

    def update_vector(self, measured_body: np.ndarray, reference: np.ndarray, sigma: float | np.ndarray) -> np.ndarray:
        """A vector observation b = A r + v; b and r in the same unit (σ per axis in that unit too)."""
        b = np.asarray(measured_body, dtype=float)
        r = np.asarray(reference, dtype=float)
        predicted = rotations.rotate(self.quaternion, np.broadcast_to(r, b.shape))
        H = np.zeros(b.shape[:-1] + (3, 6))
        H[..., :3] = -_skew(predicted)
        R = np.eye(3) * np.asarray(sigma, dtype=float)[..., None, None] ** 2
        return self._correct(b - predicted, H, R)

    def update_quaternion(self, measured: np.ndarray, sigma_rad: float) -> np.ndarray:
        """A star tracker's attitude quaternion, σ per axis in rad."""
        residual = rotations.quaternion_to_rotvec(rotations.multiply(measured, rotations.conjugate(self.quaternion)))
        H = np.zeros(residual.shape[:-1] + (3, 6))
        H[..., :3] = np.eye(3)
        return self._correct(residual, H, np.eye(3) * sigma_rad ** 2)

    # ----------------------------------------------------------------------------------- diagnostics

    def errors(self, true_quaternion: np.ndarray, true_bias_rad_s: np.ndarray) -> np.ndarray:
        """The error state δx (..., 6) against the truth: [rotvec(q_true ⊗ q̂*), β_true − β̂]."""
        dtheta = rotations.quaternion_to_rotvec(rotations.multiply(true_quaternion,
                                                                   rotations.conjugate(self.quaternion)))
        return np.concatenate([dtheta, np.asarray(true_bias_rad_s) - self.bias_rad_s], axis=-1)

    def nees(self, true_quaternion: np.ndarray, true_bias_rad_s: np.ndarray) -> np.ndarray:
        """Normalised estimation error squared δxᵀ P⁻¹ δx (chi-square with 6 degrees if consistent)."""
        e = self.errors(true_quaternion, true_bias_rad_s)
        return np.einsum("...i,...i->...", e, np.linalg.solve(self.covariance, e[..., None])[..., 0])

    def sigma(self) -> np.ndarray:
        """1σ of the six error components (..., 6): attitude in rad, bias in rad/s."""
        return np.sqrt(np.diagonal(self.covariance, axis1=-2, axis2=-1))
