"""Attitude representations (seed section 1): matrices, Euler angles, quaternions, Gibbs vectors, axis-angle.

Convention, used everywhere in the project: an attitude maps reference-frame vectors into the body frame,

    v_body = A · v_ref,

and a quaternion is scalar first, q = [q0, q1, q2, q3], with the seed's A(q)

    A(q) = [[1 − 2(q2² + q3²), 2(q1q2 − q3q0),   2(q1q3 + q2q0)],
            [2(q1q2 + q3q0),   1 − 2(q1² + q3²), 2(q2q3 − q1q0)],
            [2(q1q3 − q2q0),   2(q2q3 + q1q0),   1 − 2(q1² + q2²)]].

For q = [cos(θ/2), e·sin(θ/2)] this is the rotation of vectors by +θ about the unit axis e (right hand), so
the rotation vector is θ·e and the Gibbs (Rodrigues) vector e·tan(θ/2) = q_vec / q0. Products compose like
the matrices: A(p ⊗ q) = A(p) · A(q), i.e. q is applied first.

Euler angles, as the seed writes them:

- ``M(ϑ, ψ, φ)`` (pitch ϑ, yaw ψ, roll φ, radians; angles stored in that order) is the 3-2-1 sequence:
  a turn ψ about z, then ϑ about the new y, then φ about the new x: M = R1(φ) R2(ϑ) R3(ψ) with the frame
  rotations R1(a) = [[1, 0, 0], [0, c, s], [0, −s, c]] and so on. Singular (gimbal lock) at ϑ = ±90°, where
  only φ − ψ (ϑ = +90°) or φ + ψ (ϑ = −90°) is determined.
- ``A_yzy`` (angles ψ, α, φ stored in the order they are applied): ψ about y, then α about the new z, then
  φ about the new y: A_yzy = R2(φ) R3(α) R2(ψ). Singular at α = 0 (only ψ + φ determined) and α = π (only
  φ − ψ).

Behaviour at the singularities, never a silent NaN:

- Euler angles from a matrix at (or within ~1e-12 rad of) gimbal lock: ψ is set to 0 and φ carries the
  determined combination, so the round trip reproduces the matrix to rounding; away from it the two angles
  are taken from the combinations that stay well conditioned, so accuracy does not decay on the way in.
- Gibbs vectors at θ = ±180° do not exist (q0 = 0): :class:`SingularRepresentationError` is raised. Just
  short of it they are large but finite and convert back exactly.
- Axis-angle at θ = 0: the axis is undefined and reported as +x; the rotation vector is simply zero.
- Quaternions are a double cover: q and −q are the same attitude; results are returned with q0 ≥ 0.

Every function works on arrays with any leading shape: angles (..., 3), quaternions (..., 4),
matrices (..., 3, 3).
"""

from __future__ import annotations

import numpy as np

GIMBAL_LOCK_COS = 1e-12  # cos ϑ (or sin α) below this: at the singularity, ψ := 0
REPRESENTATIONS = ("matrix", "quaternion", "euler321", "euler_yzy", "gibbs", "rotvec")


class SingularRepresentationError(ValueError):
    """The attitude has no value in the requested representation (e.g. a Gibbs vector at 180°)."""


# ----------------------------------------------------------------------------------------- quaternions

def normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion with q0 >= 0 (the canonical one of ±q)."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0) or not np.all(np.isfinite(q)):
        raise SingularRepresentationError("a quaternion must be finite and not zero")
    q = q / n
    return np.where(q[..., :1] < 0, -q, q)


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Quaternion product p ⊗ q (scalar first), so that A(p ⊗ q) = A(p) · A(q): q is applied first."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    p0, p1, p2, p3 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[..., 0] = p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3
    out[..., 1] = p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2
    out[..., 2] = p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1
    out[..., 3] = p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis, without np.cross's axis bookkeeping (the filters call it per step)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse attitude of a unit quaternion: A(q*) = A(q)ᵀ."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A(q) · v for vectors (..., 3), without forming the matrix."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w, u = q[..., :1], q[..., 1:]
    t = 2 * _cross(u, v)
    return v + w * t + _cross(u, t)


def angle_between(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation angle (rad, 0..π) between two attitudes, accurate for small and large angles."""
    d = multiply(conjugate(p), q)
    return 2 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


# ------------------------------------------------------------------------------------------- matrices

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
    """Scalar-first quaternion (q0 >= 0) of rotation matrices (..., 3, 3), stable at every angle.

    Shepperd's method: the largest of |q0|..|q3| is found from the trace and the diagonal and the others
    from the off-diagonal sums and differences divided by it, so no square root of a small number is taken.
    """
    m = np.asarray(m, dtype=float)
    tr = np.trace(m, axis1=-2, axis2=-1)
    d = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], -1)
    k = np.argmax(d, axis=-1)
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
    q = np.select([(k == i)[..., None] for i in range(4)], cases)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def orthonormalize(m: np.ndarray) -> np.ndarray:
    """The nearest rotation matrix (polar factor), for matrices that have drifted from orthogonality."""
    u, _, vt = np.linalg.svd(np.asarray(m, dtype=float))
    d = np.linalg.det(u @ vt)
    u[..., :, 2] *= d[..., None]
    return u @ vt


def frame_rotation(axis: int, angle_rad: np.ndarray) -> np.ndarray:
    """The seed's elementary frame rotation R_axis(a) (axis 0, 1, 2 for x, y, z): R3(a) = [[c, s, 0], [−s, c, 0],
    [0, 0, 1]], which expresses a vector in a frame turned by +a about that axis."""
    a = np.asarray(angle_rad, dtype=float)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    rows = [[one, zero, zero], [zero, one, zero], [zero, zero, one]]
    rows[i][i], rows[i][j], rows[j][i], rows[j][j] = c, s, -s, c
    return np.stack([np.stack(r, -1) for r in rows], -2)


def _frame_quaternion(axis: int, angle_rad: np.ndarray) -> np.ndarray:
    """Quaternion of frame_rotation(axis, a): a vector rotation by −a about the axis."""
    half = np.asarray(angle_rad, dtype=float) / 2
    q = np.zeros(half.shape + (4,))
    q[..., 0] = np.cos(half)
    q[..., axis + 1] = -np.sin(half)
    return q


# --------------------------------------------------------------------------------------- Euler angles

def euler321_to_matrix(angles_rad: np.ndarray) -> np.ndarray:
    """The seed's M(ϑ, ψ, φ) from angles (..., 3) = (pitch ϑ, yaw ψ, roll φ)."""
    a = np.asarray(angles_rad, dtype=float)
    theta, psi, phi = np.moveaxis(a, -1, 0)
    ct, st, cs, ss, cf, sf = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi), np.cos(phi), np.sin(phi)
    return np.stack([
        np.stack([ct * cs, ct * ss, -st], -1),
        np.stack([sf * st * cs - cf * ss, sf * st * ss + cf * cs, sf * ct], -1),
        np.stack([cf * st * cs + sf * ss, cf * st * ss - sf * cs, cf * ct], -1),
    ], -2)


def matrix_to_euler321(m: np.ndarray) -> np.ndarray:
    """(ϑ, ψ, φ) of M, with ϑ in [−π/2, π/2] and ψ, φ in (−π, π]; see the module notes on gimbal lock."""
    m = np.asarray(m, dtype=float)
    m11, m12, m13 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m21, m22, m31, m32 = m[..., 1, 0], m[..., 1, 1], m[..., 2, 0], m[..., 2, 1]
    cos_theta = np.hypot(m11, m12)
    theta = np.arctan2(-m13, cos_theta)
    locked = cos_theta < GIMBAL_LOCK_COS
    psi = np.where(locked, 0.0, np.arctan2(m12, m11))
    # (1 + sin ϑ)·(sin, cos)(φ − ψ) and (1 − sin ϑ)·(sin, cos)(φ + ψ): use the one that does not vanish
    phi_minus_psi = np.arctan2(m21 - m32, m22 + m31)
    phi_plus_psi = np.arctan2(-(m21 + m32), m22 - m31)
    phi = np.where(theta >= 0, phi_minus_psi + psi, phi_plus_psi - psi)
    return np.stack([theta, psi, _wrap(phi)], -1)


def euler321_kinematics(angles_rad: np.ndarray) -> np.ndarray:
    """E (..., 3, 3) with ω_body = E · d(ϑ, ψ, φ)/dt for M(ϑ, ψ, φ) and Ṁ = −[ω×] M.

    Singular at gimbal lock (det E = −cos ϑ). Its inverse maps small body-frame rotations into angle
    changes: for M' = exp(−[δ×]) M the angles move by E⁻¹ δ, and an attitude error e with
    A_est = exp([e×]) A_true gives angle errors −E⁻¹ e, with covariance E⁻¹ P E⁻ᵀ."""
    theta, _, phi = np.moveaxis(np.asarray(angles_rad, dtype=float), -1, 0)
    ct, st, cf, sf = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    zero, one = np.zeros_like(theta), np.ones_like(theta)
    return np.stack([np.stack([zero, -st, one], -1), np.stack([cf, sf * ct, zero], -1),
                     np.stack([-sf, cf * ct, zero], -1)], -2)


def euler_yzy_to_matrix(angles_rad: np.ndarray) -> np.ndarray:
    """The seed's A_yzy from angles (..., 3) = (ψ, α, φ) in the order they are applied."""
    a = np.asarray(angles_rad, dtype=float)
    psi, alpha, phi = np.moveaxis(a, -1, 0)
    cs, ss, ca, sa, cf, sf = np.cos(psi), np.sin(psi), np.cos(alpha), np.sin(alpha), np.cos(phi), np.sin(phi)
    return np.stack([
        np.stack([cf * ca * cs - sf * ss, cf * sa, -cf * ca * ss - sf * cs], -1),
        np.stack([-sa * cs, ca, sa * ss], -1),
        np.stack([sf * ca * cs + cf * ss, sf * sa, -sf * ca * ss + cf * cs], -1),
    ], -2)


def matrix_to_euler_yzy(m: np.ndarray) -> np.ndarray:
    """(ψ, α, φ) of A_yzy, with α in [0, π] and ψ, φ in (−π, π]; ψ := 0 at α = 0 or π."""
    m = np.asarray(m, dtype=float)
    m11, m13, m21, m22, m23 = m[..., 0, 0], m[..., 0, 2], m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m31, m33 = m[..., 2, 0], m[..., 2, 2]
    sin_alpha = np.hypot(m21, m23)
    alpha = np.arctan2(sin_alpha, m22)
    locked = sin_alpha < GIMBAL_LOCK_COS
    psi = np.where(locked, 0.0, np.arctan2(m23, -m21))
    # (1 + cos α)·(sin, cos)(φ + ψ) and (1 − cos α)·(sin, cos)(φ − ψ)
    phi_plus_psi = np.arctan2(m31 - m13, m11 + m33)
    phi_minus_psi = np.arctan2(-(m31 + m13), m33 - m11)
    phi = np.where(m22 >= 0, phi_plus_psi - psi, phi_minus_psi + psi)
    return np.stack([psi, alpha, _wrap(phi)], -1)


def euler321_to_quaternion(angles_rad: np.ndarray) -> np.ndarray:
    """Quaternion of M(ϑ, ψ, φ) = R1(φ) R2(ϑ) R3(ψ), composed from the three elementary turns."""
    theta, psi, phi = np.moveaxis(np.asarray(angles_rad, dtype=float), -1, 0)
    q = multiply(_frame_quaternion(0, phi), multiply(_frame_quaternion(1, theta), _frame_quaternion(2, psi)))
    return normalize(q)


def euler_yzy_to_quaternion(angles_rad: np.ndarray) -> np.ndarray:
    """Quaternion of A_yzy = R2(φ) R3(α) R2(ψ):

        q = [cos(α/2)cos((ψ+φ)/2), −sin(α/2)sin((ψ−φ)/2), −cos(α/2)sin((ψ+φ)/2), −sin(α/2)cos((ψ−φ)/2)].

    The seed prints the same four terms with plus signs (and labels them q0, q1, q3, q4): that is the
    conjugate, the quaternion of A_yzyᵀ, i.e. the same attitude read body-to-reference. With the seed's A(q)
    and v_body = A · v_ref, the signs above are the consistent ones (tested both ways).
    """
    psi, alpha, phi = np.moveaxis(np.asarray(angles_rad, dtype=float), -1, 0)
    ca, sa = np.cos(alpha / 2), np.sin(alpha / 2)
    q = np.stack([ca * np.cos((psi + phi) / 2), -sa * np.sin((psi - phi) / 2),
                  -ca * np.sin((psi + phi) / 2), -sa * np.cos((psi - phi) / 2)], -1)
    return normalize(q)


def _wrap(angle_rad: np.ndarray) -> np.ndarray:
    """Angles into (−π, π]."""
    wrapped = np.mod(angle_rad + np.pi, 2 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


# ------------------------------------------------------------------------------ Gibbs and axis-angle

def quaternion_to_gibbs(q: np.ndarray) -> np.ndarray:
    """Gibbs (Rodrigues) vector g = q_vec / q0 = e·tan(θ/2); raises at θ = ±180°, where it does not exist."""
    q = normalize(q)
    if np.any(q[..., 0] == 0):
        raise SingularRepresentationError("a rotation of 180° has no Gibbs vector (q0 = 0); "
                                          "use a quaternion or a rotation vector for it")
    return q[..., 1:] / q[..., :1]


def gibbs_to_quaternion(g: np.ndarray) -> np.ndarray:
    """q = [1, g] / √(1 + |g|²); exact for large g (angles near 180°)."""
    g = np.asarray(g, dtype=float)
    if not np.all(np.isfinite(g)):
        raise SingularRepresentationError("a Gibbs vector must be finite (180° rotations have none)")
    scale = np.maximum(np.max(np.abs(g), axis=-1, keepdims=True), 1.0)  # keeps |g|² from overflowing
    q = np.concatenate([1 / scale, g / scale], axis=-1)
    return normalize(q)


def compose_gibbs(g_second: np.ndarray, g_first: np.ndarray) -> np.ndarray:
    """Gibbs vector of the composition A(g_second) · A(g_first): (g1 + g2 + g2 × g1) / (1 − g2 · g1).

    Raises where the composition is a 180° rotation (denominator zero)."""
    g2 = np.asarray(g_second, dtype=float)
    g1 = np.asarray(g_first, dtype=float)
    den = 1 - np.sum(g2 * g1, axis=-1, keepdims=True)
    if np.any(den == 0):
        raise SingularRepresentationError("the composition is a rotation of 180°, which has no Gibbs vector")
    return (g1 + g2 + np.cross(g2, g1)) / den


def quaternion_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector θ·e, θ in [0, π]; zero at the identity."""
    q = normalize(q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, q[..., :1])
    # θ / sin(θ/2), with its limit 2 at θ = 0 (series: 2 + θ²/12)
    factor = np.where(s > 1e-8, angle / np.where(s > 1e-8, s, 1.0), 2 + angle ** 2 / 12)
    return v * factor


def rotvec_to_quaternion(rotvec_rad: np.ndarray) -> np.ndarray:
    """q = [cos(θ/2), e·sin(θ/2)] for θ·e; smooth through θ = 0."""
    r = np.asarray(rotvec_rad, dtype=float)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half_sinc = np.where(angle > 1e-8, np.sin(angle / 2) / np.where(angle > 1e-8, angle, 1.0),
                         0.5 - angle ** 2 / 48)
    return normalize(np.concatenate([np.cos(angle / 2), r * half_sinc], axis=-1))


def quaternion_to_axis_angle(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit axis (..., 3), angle (...,) rad in [0, π]); the axis is +x at the identity, where it is undefined."""
    q = normalize(q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    axis = np.where(s > 0, v / np.where(s > 0, s, 1.0), np.array([1.0, 0.0, 0.0]))
    return axis, 2 * np.arctan2(s[..., 0], q[..., 0])


def axis_angle_to_quaternion(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise SingularRepresentationError("a rotation axis must not be the zero vector")
    half = np.asarray(angle_rad, dtype=float)[..., None] / 2
    return normalize(np.concatenate([np.cos(half), axis / n * np.sin(half)], axis=-1))


# ---------------------------------------------------------------------------------- any to any

_TO_QUATERNION = {
    "matrix": matrix_to_quaternion,
    "quaternion": normalize,
    "euler321": euler321_to_quaternion,
    "euler_yzy": euler_yzy_to_quaternion,
    "gibbs": gibbs_to_quaternion,
    "rotvec": rotvec_to_quaternion,
}
_FROM_QUATERNION = {
    "matrix": quaternion_to_matrix,
    "quaternion": normalize,
    "euler321": lambda q: matrix_to_euler321(quaternion_to_matrix(q)),
    "euler_yzy": lambda q: matrix_to_euler_yzy(quaternion_to_matrix(q)),
    "gibbs": quaternion_to_gibbs,
    "rotvec": quaternion_to_rotvec,
}


def compose(second: np.ndarray, first: np.ndarray, representation: str = "quaternion") -> np.ndarray:
    """``first`` then ``second`` (A = A(second) · A(first)), both and the result in ``representation``."""
    q = multiply(convert(second, representation, "quaternion"), convert(first, representation, "quaternion"))
    return convert(q, "quaternion", representation)


def invert(value: np.ndarray, representation: str = "quaternion") -> np.ndarray:
    """The inverse attitude (A⁻¹ = Aᵀ), in the same representation."""
    return convert(conjugate(convert(value, representation, "quaternion")), "quaternion", representation)


def convert(value: np.ndarray, source: str, target: str) -> np.ndarray:
    """Convert between any two of :data:`REPRESENTATIONS` (through the quaternion; matrices to Euler angles
    directly)."""
    for name in (source, target):
        if name not in REPRESENTATIONS:
            raise ValueError(f"unknown representation {name!r}; choose one of {', '.join(REPRESENTATIONS)}")
    if source == "matrix" and target == "euler321":
        return matrix_to_euler321(value)
    if source == "matrix" and target == "euler_yzy":
        return matrix_to_euler_yzy(value)
    return _FROM_QUATERNION[target](_TO_QUATERNION[source](value))
