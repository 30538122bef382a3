"""Wahba's problem (seed section 2): the attitude that best maps reference vectors onto body vectors.

Convention (the project's, see :mod:`bench.analysis.rotations`): the attitude maps reference-frame vectors
into the body frame, v_body = A(q) · v_ref, with the seed's A(q) for the scalar-first quaternion
q = [q0, q1, q2, q3]. The loss is the seed's eq. (2.1),

    J(A) = Σ a_i |b_i − A r_i|²,

with b_i the body and r_i the reference vectors (normalised here) and a_i the weights. Every solver works
on arrays of epochs of any leading shape.

Davenport's q-method maximises qᵀ K q, i.e. takes the eigenvector of K's largest eigenvalue, with

    K = [[σ, zᵀ], [z, S − σ I]],  B = Σ a_i b_i r_iᵀ, S = B + Bᵀ, σ = tr B, z = Σ a_i r_i × b_i

(scalar first; z has this orientation because A(q) is the seed's active rotation matrix). The seed's
matrix of eq. (2.2) is −K written with the scalar part last: its smallest eigenvalue belongs to the
optimal quaternion, where K's largest does, and its cross products U1 × U2 = −(r × b) carry the sign that
makes the two agree.

QUEST (Shuster) finds that largest eigenvalue λ by Newton's method on K's characteristic equation,
started at Σ a_i, and the eigenvector in closed form: Shuster's Gibbs-vector formula gives the first column
of adj(λI − K), [γ, (αI + βS + S²) z]. That column vanishes at a rotation of 180° (γ = q0 = 0). The method
of sequential rotations solves the problem again with the reference frame turned by 180° about x, y or z,
which moves q1, q2 or q3 into the scalar place: the column of adj(λI − K) for that component. So here all
four columns come from one adjugate (λ is the same in every turned frame) and the one belonging to the
largest component of q (the largest diagonal entry of the adjugate, since adj = c · q qᵀ) is taken; it is
never worse than half the quaternion's length, so the result is exact at and near 180°. One Rayleigh-
quotient step then refines λ and the eigenvector, which matters only when two eigenvalues of K are close
(two nearly parallel observations), where Newton's λ is the least accurate.

The q-method solves K's eigenproblem by Jacobi rotations instead of Newton's iteration on the
characteristic polynomial, then finds the eigenvector the same way; the two differ in how the eigenvalue
is found.

The work is done on component arrays (each matrix entry a contiguous array over the epochs) rather than
with batched LAPACK calls, whose per-matrix overhead dwarfs 3×3 and 4×4 arithmetic; see
``benchmarks/wahba_speed.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.analysis.rotations import matrix_to_quaternion, quaternion_to_matrix

METHODS = ("triad", "q-method", "quest", "svd")
PARALLEL_SIN = 1e-9  # |b1 × b2| below this: the vectors are parallel, the attitude undetermined
NEWTON_ITERATIONS = 50
NEWTON_TOLERANCE = 1e-12  # relative to Σ a
JACOBI_SWEEPS = 12  # upper bound; 3×3 one-sided Jacobi converges in 4 to 6
JACOBI_TOLERANCE = 1e-14  # columns count as orthogonal when |cos| between them is below this


class WahbaError(ValueError):
    """The observations do not determine an attitude."""


@dataclass(frozen=True)
class WahbaSolution:
    quaternion: np.ndarray  # (..., 4) scalar first, q0 >= 0
    matrix: np.ndarray  # (..., 3, 3): v_body = matrix · v_ref
    loss: np.ndarray  # (...,) J at the solution
    covariance: np.ndarray  # (..., 3, 3) attitude-error covariance in the body frame, rad², weights read as 1/σ²
    valid: np.ndarray  # (...,) False for epochs that did not determine an attitude


def _prepare(body, reference, weights):
    """Unit vectors and weights. One epoch with a zero or non-finite vector is an error; in a batch such an
    observation only loses its weight (a sensor that dropped out), and its epoch may then be invalid."""
    b = np.asarray(body, dtype=float)
    r = np.asarray(reference, dtype=float)
    if b.shape != r.shape or b.ndim < 2 or b.shape[-1] != 3:
        raise WahbaError(f"body and reference must both have shape (..., n, 3), not {b.shape} and {r.shape}")
    if b.shape[-2] < 2:
        raise WahbaError("at least two vector observations are needed to determine an attitude")
    w = np.ones(b.shape[:-1]) if weights is None else np.broadcast_to(np.asarray(weights, float), b.shape[:-1])
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise WahbaError("weights must be finite and not negative")
    with np.errstate(invalid="ignore", over="ignore"):
        nb = np.sqrt(np.einsum("...i,...i->...", b, b))[..., None]
        nr = np.sqrt(np.einsum("...i,...i->...", r, r))[..., None]
    bad = ~((nb > 0) & (nr > 0) & np.isfinite(nb) & np.isfinite(nr))[..., 0]
    if np.any(bad):
        if b.ndim == 2:
            raise WahbaError("every observation must be a finite, non-zero vector")
        w = np.where(bad, 0.0, w)
        b = np.where(bad[..., None], [1.0, 0.0, 0.0], b)
        r = np.where(bad[..., None], [1.0, 0.0, 0.0], r)
        nb, nr = np.where(bad[..., None], 1.0, nb), np.where(bad[..., None], 1.0, nr)
    return b / nb, r / nr, w


def _components(m: np.ndarray) -> np.ndarray:
    """(..., i, j) → (i, j, ...) contiguous: each entry a flat array over the epochs."""
    return np.ascontiguousarray(np.moveaxis(m, (-2, -1), (0, 1)))


def _matrix(c: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_components`."""
    return np.moveaxis(c, (0, 1), (-2, -1))


def _det3(m) -> np.ndarray:
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def _inverse3(m) -> np.ndarray:
    """Inverse of 3×3 component matrices by the adjugate (singular ones give inf/NaN; callers mask them)."""
    adj = np.array([[m[1][1] * m[2][2] - m[1][2] * m[2][1], m[0][2] * m[2][1] - m[0][1] * m[2][2],
                     m[0][1] * m[1][2] - m[0][2] * m[1][1]],
                    [m[1][2] * m[2][0] - m[1][0] * m[2][2], m[0][0] * m[2][2] - m[0][2] * m[2][0],
                     m[0][2] * m[1][0] - m[0][0] * m[1][2]],
                    [m[1][0] * m[2][1] - m[1][1] * m[2][0], m[0][1] * m[2][0] - m[0][0] * m[2][1],
                     m[0][0] * m[1][1] - m[0][1] * m[1][0]]])
    det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return adj / det


def _adjugate4_symmetric(m) -> np.ndarray:
    """adj(M) of symmetric 4×4 component matrices, from the 2×2 minors of rows 0-1 and rows 2-3."""
    s0 = m[0][0] * m[1][1] - m[1][0] * m[0][1]
    s1 = m[0][0] * m[1][2] - m[1][0] * m[0][2]
    s2 = m[0][0] * m[1][3] - m[1][0] * m[0][3]
    s3 = m[0][1] * m[1][2] - m[1][1] * m[0][2]
    s4 = m[0][1] * m[1][3] - m[1][1] * m[0][3]
    s5 = m[0][2] * m[1][3] - m[1][2] * m[0][3]
    c5 = m[2][2] * m[3][3] - m[3][2] * m[2][3]
    c4 = m[2][1] * m[3][3] - m[3][1] * m[2][3]
    c3 = m[2][1] * m[3][2] - m[3][1] * m[2][2]
    c2 = m[2][0] * m[3][3] - m[3][0] * m[2][3]
    c1 = m[2][0] * m[3][2] - m[3][0] * m[2][2]
    a00 = m[1][1] * c5 - m[1][2] * c4 + m[1][3] * c3
    a01 = -m[0][1] * c5 + m[0][2] * c4 - m[0][3] * c3
    a02 = m[3][1] * s5 - m[3][2] * s4 + m[3][3] * s3
    a03 = -m[2][1] * s5 + m[2][2] * s4 - m[2][3] * s3
    a11 = m[0][0] * c5 - m[0][2] * c2 + m[0][3] * c1
    a12 = -m[3][0] * s5 + m[3][2] * s2 - m[3][3] * s1
    a13 = m[2][0] * s5 - m[2][2] * s2 + m[2][3] * s1
    a22 = m[3][0] * s4 - m[3][1] * s2 + m[3][3] * s0
    a23 = -m[2][0] * s4 + m[2][1] * s2 - m[2][3] * s0
    a33 = m[2][0] * s3 - m[2][1] * s1 + m[2][2] * s0
    return np.array([[a00, a01, a02, a03], [a01, a11, a12, a13], [a02, a12, a22, a23], [a03, a13, a23, a33]])


def _profile(b, r, w):
    """B = Σ a b rᵀ and M = Σ a b bᵀ as component matrices, and Σ a."""
    both = np.swapaxes(b * w[..., None], -1, -2) @ np.concatenate([r, b], axis=-1)  # one batched product
    return _components(both[..., :3]), _components(both[..., 3:]), w.sum(axis=-1)


def _validity(M, total):
    """An epoch is valid when at least two observations with weight are not parallel.

    Σ a b bᵀ then has rank 2 or more, i.e. the trace of its adjugate (the sum of the products of its
    eigenvalues in pairs, a1·a2·sin²θ for two vectors at angle θ) is not zero.
    """
    kappa = (M[0][0] * M[1][1] - M[0][1] ** 2 + M[0][0] * M[2][2] - M[0][2] ** 2 + M[1][1] * M[2][2]
             - M[1][2] ** 2)
    return (total > 0) & (kappa > PARALLEL_SIN ** 2 * np.maximum(total, 1e-300) ** 2)


def _davenport_k(B) -> np.ndarray:
    """K as a 4×4 component matrix (z read off B's antisymmetric part: z = Σ a r × b)."""
    sigma = B[0][0] + B[1][1] + B[2][2]
    z = (B[2][1] - B[1][2], B[0][2] - B[2][0], B[1][0] - B[0][1])
    S = B + np.swapaxes(B, 0, 1)
    return np.array([[sigma, z[0], z[1], z[2]],
                     [z[0], S[0][0] - sigma, S[0][1], S[0][2]],
                     [z[1], S[1][0], S[1][1] - sigma, S[1][2]],
                     [z[2], S[2][0], S[2][1], S[2][2] - sigma]])


def _newton_lambda(B, total):
    """K's largest eigenvalue by Newton's method on Shuster's form of the characteristic equation."""
    sigma = B[0][0] + B[1][1] + B[2][2]
    z = np.array([B[2][1] - B[1][2], B[0][2] - B[2][0], B[1][0] - B[0][1]])
    S = B + np.swapaxes(B, 0, 1)
    kappa = (S[1][1] * S[2][2] - S[1][2] ** 2 + S[0][0] * S[2][2] - S[0][2] ** 2 + S[0][0] * S[1][1]
             - S[0][1] ** 2)  # trace of adj(S)
    delta = _det3(S)
    Sz = np.einsum("ij...,j...->i...", S, z)
    a = sigma ** 2 - kappa
    b = sigma ** 2 + (z * z).sum(axis=0)
    c = delta + (z * Sz).sum(axis=0)
    d = (Sz * Sz).sum(axis=0)
    constant = a * b + c * sigma - d
    lam = total.copy()
    # from λ = Σa (≥ λmax) Newton falls monotonically onto the largest root; rounding in f leaves steps of
    # ~1e-13·Σa, so the loop stops above that and the Rayleigh step in _quest does the rest
    tolerance = NEWTON_TOLERANCE * np.maximum(total, 1e-300)
    for _ in range(NEWTON_ITERATIONS):
        lam2 = lam * lam
        f = lam2 * lam2 - (a + b) * lam2 - c * lam + constant
        fp = 4 * lam2 * lam - 2 * (a + b) * lam - c
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(fp != 0, f / fp, 0.0)
        lam -= step
        if not np.any(np.abs(step) > tolerance):
            break
    return lam


def _top_eigenvector(K, lam):
    """The largest column of adj(λI − K), i.e. QUEST with the sequential rotation that suits the epoch."""
    M = -K
    for i in range(4):
        M[i][i] = M[i][i] + lam
    adj = _adjugate4_symmetric(M)
    k = np.argmax(np.array([adj[0][0], adj[1][1], adj[2][2], adj[3][3]]), axis=0)
    return np.take_along_axis(adj, k[None, None], axis=1)[:, 0]


def _quest(B, total):
    K = _davenport_k(B)
    return _refined_eigenvector(K, _newton_lambda(B, total))


def _refined_eigenvector(K, lam):
    """The eigenvector of K for its largest eigenvalue λ (given to within rounding or a little more)."""
    q = _top_eigenvector(K, lam)
    # Rayleigh-quotient refinement: λ from the eigenvector, then one step of inverse iteration (adj(λI − K) q)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.sqrt((q * q).sum(axis=0))
        lam = np.einsum("i...,ij...,j...->...", q, K, q)
        M = -K
        for i in range(4):
            M[i][i] = M[i][i] + lam
        y = np.einsum("ij...,j...->i...", _adjugate4_symmetric(M), q)
        y = y / np.sqrt((y * y).sum(axis=0))
    good = np.all(np.isfinite(y), axis=0)
    return np.moveaxis(np.where(good, y, q), 0, -1)


_PAIRS4 = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def _jacobi_eigenvalues(K) -> np.ndarray:
    """The four eigenvalues of symmetric 4×4 component matrices by cyclic Jacobi rotations, each rotation
    zeroing one off-diagonal pair; sweeps stop when the off-diagonal part is below 1e-10 of K. Vectorised over
    the epochs this takes about 0.6 µs per matrix, where LAPACK's per-matrix call takes 1 µs."""
    a = {(i, j): K[i][j].copy() for i in range(4) for j in range(i, 4)}

    def key(i, j):
        return (i, j) if i <= j else (j, i)

    scale2 = sum(a[(i, j)] ** 2 * (1 if i == j else 2) for i, j in a)
    for _ in range(JACOBI_SWEEPS):
        for p, q in _PAIRS4:
            apq = a[(p, q)]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                tau = (a[(q, q)] - a[(p, p)]) / (2 * apq)
                t = np.sign(tau) / (np.abs(tau) + np.sqrt(1 + tau * tau))
            t = np.where(apq != 0, np.where(tau == 0, 1.0, t), 0.0)
            c = 1 / np.sqrt(1 + t * t)
            s = t * c
            a[(p, p)] = a[(p, p)] - t * apq
            a[(q, q)] = a[(q, q)] + t * apq
            a[(p, q)] = np.zeros_like(apq)
            for r in range(4):
                if r != p and r != q:
                    arp, arq = a[key(r, p)], a[key(r, q)]
                    a[key(r, p)], a[key(r, q)] = c * arp - s * arq, s * arp + c * arq
        off2 = sum(a[(i, j)] ** 2 for i, j in _PAIRS4)
        if not np.any(off2 > 1e-20 * scale2):
            break
    return np.array([a[(i, i)] for i in range(4)])


def _q_method(B):
    """Davenport: the eigenproblem of K, solved by Jacobi rotations; the largest eigenvalue's eigenvector
    then from adj(λI − K), refined once, as in QUEST."""
    K = _davenport_k(B)
    return _refined_eigenvector(K, _jacobi_eigenvalues(K).max(axis=0))


def _jacobi_svd(B):
    """One-sided (Hestenes) Jacobi: plane rotations V make the columns of W = B·V orthogonal, so that
    W = UΣ. Accurate to rounding for every singular value, zero ones included. Returns the columns of W,
    each a (3, ...) array; V is not kept (the right singular vectors follow from Bᵀ W, see below). The
    column norms are computed afresh for every rotation: updated ones lose the small singular values to
    cancellation, and the rotations then stop converging quadratically."""
    W = [np.ascontiguousarray(B[:, j]) for j in range(3)]
    for _ in range(JACOBI_SWEEPS):
        converged = True
        for p, q in ((0, 1), (0, 2), (1, 2)):
            wp, wq = W[p], W[q]
            gamma = wp[0] * wq[0] + wp[1] * wq[1] + wp[2] * wq[2]
            alpha = wp[0] * wp[0] + wp[1] * wp[1] + wp[2] * wp[2]
            beta = wq[0] * wq[0] + wq[1] * wq[1] + wq[2] * wq[2]
            # not yet orthogonal relative to the two columns' own lengths: a small singular value's vector
            # is only right once its column is orthogonal at its own scale, not at |B|'s
            rotate = (gamma * gamma > JACOBI_TOLERANCE ** 2 * alpha * beta) & (alpha * beta > 1e-300)
            if not np.any(rotate):
                continue
            converged = False
            with np.errstate(divide="ignore", invalid="ignore"):
                zeta = (beta - alpha) / (2 * gamma)
                t = np.sign(zeta) / (np.abs(zeta) + np.sqrt(1 + zeta * zeta))
            t = np.where(rotate, np.where(zeta == 0, 1.0, t), 0.0)
            c = 1 / np.sqrt(1 + t * t)
            s = c * t
            W[p], W[q] = c * wp - s * wq, s * wp + c * wq
        if converged:
            break
    return W


def _svd_rotation(B):
    """Markley's SVD method: A = U diag(1, 1, det U · det V) Vᵀ for B = U Σ Vᵀ.

    Built from the two largest singular triplets as A = U′V′ᵀ with U′ = [u1, u2, u1 × u2] and
    V′ = [v1, v2, v1 × v2]: that is Markley's matrix (the smallest singular value may be zero, as it is
    for two observations, and its vectors then come from the cross products). With w_i = σ_i u_i the
    columns Jacobi leaves, u_i = w_i / |w_i| and v_i = Bᵀ w_i / |w_i|²."""
    W = _jacobi_svd(B)
    norms = np.array([w[0] * w[0] + w[1] * w[1] + w[2] * w[2] for w in W])
    smallest = np.argmin(norms, axis=0)
    first = np.where(smallest == 0, 1, 0)  # the other two columns
    second = np.where(smallest == 2, 1, 2)
    Wa = np.array(W)

    def pick(stack, index):
        return np.take_along_axis(stack, index[None, None], axis=0)[0]

    w1, w2 = pick(Wa, first), pick(Wa, second)
    n1, n2 = pick(norms[:, None], first), pick(norms[:, None], second)
    with np.errstate(invalid="ignore", divide="ignore"):
        u1, u2 = w1 / np.sqrt(n1), w2 / np.sqrt(n2)
        v1 = np.einsum("ji...,j...->i...", B, w1) / n1
        v2 = np.einsum("ji...,j...->i...", B, w2) / n2
    u3, v3 = np.cross(u1, u2, axis=0), np.cross(v1, v2, axis=0)
    return u1[:, None] * v1[None] + u2[:, None] * v2[None] + u3[:, None] * v3[None]


def _triad(b, r):
    """TRIAD: the first observation exactly, the second only for the plane they span."""
    def frame(v1, v2):
        v1 = np.moveaxis(v1, -1, 0)
        t2 = np.cross(v1, np.moveaxis(v2, -1, 0), axis=0)
        t2 = t2 / np.maximum(np.sqrt((t2 * t2).sum(axis=0)), 1e-300)
        return v1, t2, np.cross(v1, t2, axis=0)
    fb, fr = frame(b[..., 0, :], b[..., 1, :]), frame(r[..., 0, :], r[..., 1, :])
    return sum(x[:, None] * y[None] for x, y in zip(fb, fr, strict=True))


def solve(body, reference, weights=None, method: str = "quest") -> WahbaSolution:
    """Solve Wahba's problem for arrays of epochs (..., n, 3), n >= 2; vectors need not be unit length.

    A single epoch that does not determine an attitude (parallel vectors, zero weights) raises
    :class:`WahbaError`; in a batch such epochs come back with ``valid`` False (and NaN results).
    """
    if method not in METHODS:
        raise WahbaError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    b, r, w = _prepare(body, reference, weights)
    B, M, total = _profile(b, r, w)
    valid = _validity(M, total)
    if b.ndim == 2 and not valid:
        raise WahbaError("the observations do not determine an attitude: they are parallel, or fewer than two "
                         "carry weight")
    with np.errstate(invalid="ignore", divide="ignore"):  # degenerate epochs are marked below
        if method in ("svd", "triad"):
            A = _matrix(_svd_rotation(B) if method == "svd" else _triad(b, r))
            q = matrix_to_quaternion(A)
        else:
            q = _q_method(B) if method == "q-method" else _quest(B, total)
            q = q / np.linalg.norm(q, axis=-1, keepdims=True)
            q = np.where(q[..., :1] < 0, -q, q)
            A = quaternion_to_matrix(q)
    residual = b - r @ np.swapaxes(A, -1, -2)
    loss = ((residual * residual).sum(axis=-1) * w).sum(axis=-1)
    info = -M  # Σ a (I − b bᵀ): the Fisher information of the attitude error, weights as 1/σ²
    for i in range(3):
        info[i][i] = info[i][i] + np.where(valid, total, 1.0)
    cov = _matrix(_inverse3(info))
    nan = ~valid
    if np.any(nan):
        q = np.where(nan[..., None], np.nan, q)
        A = np.where(nan[..., None, None], np.nan, A)
        loss = np.where(nan, np.nan, loss)
        cov = np.where(nan[..., None, None], np.nan, cov)
    return WahbaSolution(q, A, loss, cov, valid)
