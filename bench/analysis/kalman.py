"""The linear Kalman filter of the seed's section 3.1, with its equations as the seed writes them.

Process model, continuous: ẋ(t) = F x(t) + ω(t), E⟨ω(t) ωᵀ(s)⟩ = δ(t − s) Q; or discrete:
x_k = Φ_{k−1} x_{k−1} + ω_k, E⟨ω_k ω_iᵀ⟩ = Δ(k − i) Q_k. Measurements z_k = H_k x_k + v_k, E⟨v_k v_iᵀ⟩ = R_k.

Prediction (continuous model, F and Q constant over the step dt): the seed's ẋ = F x and
Ṗ = F P + P Fᵀ + Q, integrated exactly: x⁻ = Φ x⁺ with Φ = e^{F dt}, and P⁻ = Φ P⁺ Φᵀ + Q_d with
Q_d = ∫₀^dt e^{F s} Q e^{Fᵀ s} ds (Van Loan's block-exponential method).

Update, as the seed writes it:

    K̄_k = P⁻ Hᵀ [H P⁻ Hᵀ + R]⁻¹,  K¹_k = I − K̄_k H,  x̂⁺ = K¹_k x̂⁻ + K̄_k z_k,  P⁺ = (I − K̄_k H) P⁻.

The last form is exact only with the optimal gain and loses symmetry to rounding; ``joseph=True`` uses
P⁺ = K¹ P⁻ K¹ᵀ + K̄ R K̄ᵀ instead, which stays symmetric and positive for any gain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


def discretize(F: np.ndarray, Q: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Q_d) for ẋ = F x + ω over dt_s, by Van Loan's method: the exponential of
    [[−F, Q], [0, Fᵀ]]·dt holds Φᵀ in its lower right block and Φ⁻¹ Q_d in its upper right."""
    F = np.atleast_2d(np.asarray(F, dtype=float))
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    n = F.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -F
    block[:n, n:] = Q
    block[n:, n:] = F.T
    e = expm(block * dt_s)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return phi, (qd + qd.T) / 2


@dataclass
class LinearKalmanFilter:
    """State estimate x (n,) and its covariance P (n, n) = E⟨(x − x̂)(x − x̂)ᵀ⟩ (the seed's eq. 3.1)."""

    x: np.ndarray
    P: np.ndarray
    joseph: bool = False

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float).reshape(-1)
        self.P = np.atleast_2d(np.asarray(self.P, dtype=float))
        if self.P.shape != (self.x.size, self.x.size):
            raise ValueError(f"P must be {self.x.size}×{self.x.size} for a state of {self.x.size}, not {self.P.shape}")

    def predict(self, F: np.ndarray, Q: np.ndarray, dt_s: float) -> None:
        """Continuous-model prediction over dt_s."""
        phi, qd = discretize(F, Q, dt_s)
        self.predict_discrete(phi, qd)

    def predict_discrete(self, Phi: np.ndarray, Q: np.ndarray) -> None:
        """x⁻ = Φ x⁺, P⁻ = Φ P⁺ Φᵀ + Q."""
        Phi = np.atleast_2d(np.asarray(Phi, dtype=float))
        self.x = Phi @ self.x
        self.P = Phi @ self.P @ Phi.T + np.atleast_2d(Q)

    def update(self, z: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The seed's observational update; returns the innovation z − H x̂⁻."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        H = np.atleast_2d(np.asarray(H, dtype=float))
        R = np.atleast_2d(np.asarray(R, dtype=float))
        innovation = z - H @ self.x
        S = H @ self.P @ H.T + R
        gain = np.linalg.solve(S.T, H @ self.P.T).T  # K̄ = P⁻ Hᵀ S⁻¹
        k1 = np.eye(self.x.size) - gain @ H
        self.x = k1 @ self.x + gain @ z
        if self.joseph:
            self.P = k1 @ self.P @ k1.T + gain @ R @ gain.T
        else:
            self.P = k1 @ self.P
        return innovation
