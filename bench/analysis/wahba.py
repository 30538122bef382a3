"""Wahba's problem (seed section 2): the attitude that best maps reference vectors onto body vectors.

Convention (the project's): the attitude maps reference-frame vectors into the
body frame, v_body = A(q) · v_ref, with the seed's A(q) for the scalar-first
quaternion q = [q0, q1, q2, q3]. The loss is the seed's eq. (2.1),

    J(A) = Σ a_i |b_i − A r_i|²,

with b_i the body and r_i the reference vectors (normalised here) and a_i the
weights. Every solver works on arrays of epochs of any leading shape.

Davenport's q-method maximises qᵀ K q with

    K = [[σ, zᵀ], [z, S − σ I]],  B = Σ a_i b_i r_iᵀ, S = B + Bᵀ, σ = tr B, z = Σ a_i r_i × b_i

(scalar first; z has this orientation because A(q) is the seed's active
rotation matrix). The seed's matrix of eq. (2.2) is −K written with the scalar
part last: its smallest eigenvalue belongs to the optimal quaternion, where
K's largest does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

METHODS = ("triad", "q-method", "quest", "svd")
PARALLEL_SIN = 1e-9  # |b1 × b2| below this: the vectors are parallel, the attitude undetermined
FLIP_BELOW = 0.3  # QUEST turns the references by 180° first when the solution's |q0| is below this


class WahbaError(ValueError):
    """The observations do not determine an attitude."""


@dataclass(frozen=True)
class WahbaSolution:
    quaternion: np.ndarray  # (..., 4) scalar first, q0 >= 0
    matrix: np.ndarray  # (..., 3, 3): v_body = matrix · v_ref
    loss: np.ndarray  # (...,) J at the solution
    covariance: np.ndarray  # (..., 3, 3) attitude-error covariance in the body frame, rad², weights read as 1/σ²
    valid: np.ndarray  # (...,) False for epochs that did not determine an attitude


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """The seed's A(q) for scalar-first quaternions (..., 4); v_body = A(q) · v_ref."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q0, q1, q2, q3 = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (q2 ** 2 + q3 ** 2), 2 * (q1 * q2 - q3 * q0), 2 * (q1 * q3 + q2 * q0)], -1),
        np.stack([2 * (q1 * q2 + q3 * q0), 1 - 2 * (q1 ** 2 + q3 ** 2), 2 * (q2 * q3 - q1 * q0)], -1),
        np.stack([2 * (q1 * q3 - q2 * q0), 2 * (q2 * q3 + q1 * q0), 1 - 2 * (q1 ** 2 + q2 ** 2)], -1),
    ], -2)


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Scalar-first quaternion (q0 >= 0) of rotation matrices (..., 3, 3), stable at every angle (Shepperd)."""
    m = np.asarray(m, dtype=float)
    tr = np.trace(m, axis1=-2, axis2=-1)
    d = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], -1)
    k = np.argmax(d, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    s = np.sqrt(np.maximum(1 + 2 * np.take_along_axis(d, k[..., None], -1)[..., 0] - tr, 0.0)) * 2  # 4·|q_k|
    c0 = m[..., 2, 1] - m[..., 1, 2]
    c1 = m[..., 0, 2] - m[..., 2, 0]
    c2 = m[..., 1, 0] - m[..., 0, 1]
    a01 = m[..., 0, 1] + m[..., 1, 0]
    a02 = m[..., 0, 2] + m[..., 2, 0]
    a12 = m[..., 1, 2] + m[..., 2, 1]
    cases = [
        np.stack([s / 4, c0 / s, c1 / s, c2 / s], -1),
        np.stack([c0 / s, s / 4, a01 / s, a02 / s], -1),
        np.stack([c1 / s, a01 / s, s / 4, a12 / s], -1),
        np.stack([c2 / s, a02 / s, a12 / s, s / 4], -1),
    ]
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, case in enumerate(cases):
            q[k == i] = case[k == i]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def _prepare(body, reference, weights):
    b = np.asarray(body, dtype=float)
    r = np.asarray(reference, dtype=float)
    if b.shape != r.shape or b.ndim < 2 or b.shape[-1] != 3:
        raise WahbaError(f"body and reference must both have shape (..., n, 3), not {b.shape} and {r.shape}")
    if b.shape[-2] < 2:
        raise WahbaError("at least two vector observations are needed to determine an attitude")
    nb, nr = np.linalg.norm(b, axis=-1, keepdims=True), np.linalg.norm(r, axis=-1, keepdims=True)
    if np.any(nb == 0) or np.any(nr == 0) or not (np.all(np.isfinite(b)) and np.all(np.isfinite(r))):
        raise WahbaError("every observation must be a finite, non-zero vector")
    b, r = b / nb, r / nr
    w = np.ones(b.shape[:-1]) if weights is None else np.broadcast_to(np.asarray(weights, float), b.shape[:-1])
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise WahbaError("weights must be finite and not negative")
    return b, r, w


def _validity(b, w):
    """An epoch is valid when at least two observations with weight are not parallel.

    Σ a b bᵀ then has rank 2 or more, i.e. the trace of its adjugate (the sum of the products of its
    eigenvalues in pairs, a1·a2·sin²θ for two vectors at angle θ) is not zero.
    """
    total = w.sum(axis=-1)
    m = np.einsum("...i,...ij,...ik->...jk", w, b, b)  # Σ a b bᵀ
    kappa = (m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] ** 2 + m[..., 0, 0] * m[..., 2, 2] - m[..., 0, 2] ** 2
             + m[..., 1, 1] * m[..., 2, 2] - m[..., 1, 2] ** 2)
    return (total > 0) & (kappa > PARALLEL_SIN ** 2 * np.maximum(total, 1e-300) ** 2)


def _profile(b, r, w):
    B = np.einsum("...i,...ij,...ik->...jk", w, b, r)  # Σ a b rᵀ
    z = np.einsum("...i,...ij->...j", w, np.cross(r, b))
    return B, z


def _davenport_k(B, z):
    sigma = np.trace(B, axis1=-2, axis2=-1)
    S = B + np.swapaxes(B, -1, -2)
    K = np.zeros(B.shape[:-2] + (4, 4))
    K[..., 0, 0] = sigma
    K[..., 0, 1:] = z
    K[..., 1:, 0] = z
    K[..., 1:, 1:] = S - sigma[..., None, None] * np.eye(3)
    return K


def _q_method(B, z):
    _, vectors = np.linalg.eigh(_davenport_k(B, z))
    return vectors[..., :, -1]


def _quest_once(B, z, total, iterations=50):
    """Shuster's QUEST: Newton on the characteristic equation, then the Gibbs vector formula.
    Returns the (unnormalised) quaternion and γ, which vanishes at a rotation of 180°."""
    sigma = np.trace(B, axis1=-2, axis2=-1)
    S = B + np.swapaxes(B, -1, -2)
    kappa = (S[..., 1, 1] * S[..., 2, 2] - S[..., 1, 2] ** 2 + S[..., 0, 0] * S[..., 2, 2] - S[..., 0, 2] ** 2
             + S[..., 0, 0] * S[..., 1, 1] - S[..., 0, 1] ** 2)  # trace of adj(S)
    delta = np.linalg.det(S)
    Sz = np.einsum("...ij,...j->...i", S, z)
    a = sigma ** 2 - kappa
    b = sigma ** 2 + np.einsum("...i,...i->...", z, z)
    c = delta + np.einsum("...i,...i->...", z, Sz)
    d = np.einsum("...i,...i->...", Sz, Sz)
    lam = total.copy()
    for _ in range(iterations):
        f = lam ** 4 - (a + b) * lam ** 2 - c * lam + (a * b + c * sigma - d)
        fp = 4 * lam ** 3 - 2 * (a + b) * lam - c
        step = np.where(fp != 0, f / np.where(fp != 0, fp, 1.0), 0.0)
        lam = lam - step
        if np.all(np.abs(step) <= 1e-15 * np.maximum(total, 1e-300)):
            break
    alpha = lam ** 2 - sigma ** 2 + kappa
    beta = lam - sigma
    gamma = (lam + sigma) * alpha - delta
    S2z = np.einsum("...ij,...j->...i", S, Sz)
    x = alpha[..., None] * z + beta[..., None] * Sz + S2z
    return np.concatenate([gamma[..., None], x], axis=-1), gamma


# 180° rotations about x, y, z as (scalar-first) quaternions and matrices: the sequential rotations
_FLIPS = [np.array([0.0, 1, 0, 0]), np.array([0.0, 0, 1, 0]), np.array([0.0, 0, 0, 1])]


def _quest(b, r, w):
    """QUEST with sequential rotations: when γ is small (near 180°) the reference frame is first turned
    by 180° about the axis that makes the rotation left to find farthest from 180°, which keeps the
    Gibbs formula well conditioned, and the turn is composed back."""
    total = w.sum(axis=-1)
    B, z = _profile(b, r, w)
    q, gamma = _quest_once(B, z, total)
    norm = np.linalg.norm(q, axis=-1)
    score = np.abs(gamma) / np.maximum(norm, 1e-300)  # |q0| of the solution
    # at exactly 180° γ and the vector part both vanish (|q| ~ total³ otherwise): their ratio means nothing
    near_180 = (score < FLIP_BELOW) | (norm < 1e-6 * total ** 3)
    if not np.any(near_180):
        return q
    # only the epochs near 180° are solved again, from references turned by 180° about x, y and z
    q, score = q.copy(), score.copy()
    bn, rn, wn = b[near_180], r[near_180], w[near_180]
    best_q, best_score = q[near_180], score[near_180]
    for flip in _FLIPS:
        Rf = quaternion_to_matrix(flip)  # A_true = A' · Rf with A' found from the turned references
        Bf, zf = _profile(bn, np.einsum("ij,...nj->...ni", Rf, rn), wn)
        qf, gf = _quest_once(Bf, zf, wn.sum(axis=-1))
        sf = np.abs(gf) / np.maximum(np.linalg.norm(qf, axis=-1), 1e-300)
        better = sf > best_score
        best_q = np.where(better[..., None], _multiply(qf, np.broadcast_to(flip, qf.shape)), best_q)
        best_score = np.where(better, sf, best_score)
    q[near_180] = best_q
    return q


def _polish(K, q, total):
    """One step of inverse iteration at the top of K's spectrum: Newton's λ and the Gibbs formula leave
    ~1e-12 of error when two eigenvalues of K are close (two nearly parallel observations); this takes
    it to rounding level at the price of one 4×4 solve."""
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    lam = np.einsum("...i,...ij,...j->...", q, K, q)  # Rayleigh quotient
    shift = lam + 1e-9 * np.maximum(total, 1e-300)
    with np.errstate(all="ignore"):
        y = np.linalg.solve(K - shift[..., None, None] * np.eye(4), q[..., None])[..., 0]
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    good = np.all(np.isfinite(y), axis=-1)
    y = np.where((np.einsum("...i,...i->...", y, q) < 0)[..., None], -y, y)
    return np.where(good[..., None], y, q)


def _multiply(p, q):
    """Quaternion product p ⊗ q (scalar first), so that A(p ⊗ q) = A(p) · A(q)."""
    p0, p1, p2, p3 = np.moveaxis(p, -1, 0)
    q0, q1, q2, q3 = np.moveaxis(q, -1, 0)
    return np.stack([p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3, p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
                     p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1, p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0], -1)


def _svd(B):
    U, _, Vt = np.linalg.svd(B)
    d = np.linalg.det(U) * np.linalg.det(Vt)
    D = np.zeros(B.shape[:-2] + (3, 3))
    D[..., 0, 0] = 1
    D[..., 1, 1] = 1
    D[..., 2, 2] = d
    return U @ D @ Vt


def _triad(b, r):
    """TRIAD: the first observation exactly, the second only for the plane they span."""
    def frame(v1, v2):
        t2 = np.cross(v1, v2)
        t2 = t2 / np.maximum(np.linalg.norm(t2, axis=-1, keepdims=True), 1e-300)
        return np.stack([v1, t2, np.cross(v1, t2)], -1)
    return frame(b[..., 0, :], b[..., 1, :]) @ np.swapaxes(frame(r[..., 0, :], r[..., 1, :]), -1, -2)


def _inverse3(m: np.ndarray) -> np.ndarray:
    """Inverse of symmetric-or-not 3×3 matrices (..., 3, 3) by the adjugate: far cheaper per matrix than
    a batched LAPACK call."""
    a, b, c = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    d, e, f = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    g, h, i = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    adj = np.stack([np.stack([e * i - f * h, c * h - b * i, b * f - c * e], -1),
                    np.stack([f * g - d * i, a * i - c * g, c * d - a * f], -1),
                    np.stack([d * h - e * g, b * g - a * h, a * e - b * d], -1)], -2)
    det = a * adj[..., 0, 0] + b * adj[..., 1, 0] + c * adj[..., 2, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return adj / det[..., None, None]


def solve(body, reference, weights=None, method: str = "quest") -> WahbaSolution:
    """Solve Wahba's problem for arrays of epochs (..., n, 3), n >= 2; vectors need not be unit length.

    A single epoch that does not determine an attitude (parallel vectors, zero weights) raises
    :class:`WahbaError`; in a batch such epochs come back with ``valid`` False (and NaN results).
    """
    if method not in METHODS:
        raise WahbaError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    b, r, w = _prepare(body, reference, weights)
    valid = _validity(b, w)
    if b.ndim == 2 and not valid:
        raise WahbaError("the observations do not determine an attitude: they are parallel, or fewer than two "
                         "carry weight")
    if method == "svd":
        B, _ = _profile(b, r, w)
        A = _svd(B)
        q = matrix_to_quaternion(A)
    elif method == "triad":
        A = _triad(b, r)
        q = matrix_to_quaternion(A)
    else:
        B, z = _profile(b, r, w)
        if method == "q-method":
            q = _q_method(B, z)
        else:
            q = _polish(_davenport_k(B, z), _quest(b, r, w), w.sum(axis=-1))
        with np.errstate(invalid="ignore", divide="ignore"):  # degenerate epochs are marked below
            q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        q = np.where(q[..., :1] < 0, -q, q)
        A = quaternion_to_matrix(q)
    residual = b - np.einsum("...ij,...nj->...ni", A, r)
    loss = np.einsum("...n,...n->...", w, np.einsum("...ni,...ni->...n", residual, residual))
    info = np.einsum("...n,...nij->...ij", w, np.eye(3) - np.einsum("...ni,...nj->...nij", b, b))
    cov = _inverse3(np.where(valid[..., None, None], info, np.eye(3)))
    nan = ~valid
    if np.any(nan):
        q = np.where(nan[..., None], np.nan, q)
        A = np.where(nan[..., None, None], np.nan, A)
        loss = np.where(nan, np.nan, loss)
        cov = np.where(nan[..., None, None], np.nan, cov)
    return WahbaSolution(q, A, loss, cov, valid)
