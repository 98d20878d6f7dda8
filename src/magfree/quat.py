"""Quaternion algebra, vectorised over samples.

This module is the only place in magfree where quaternion algebra lives.

Conventions (``docs/conventions.md``):

- a quaternion is an array ``(..., 4)`` ordered ``w, x, y, z`` (scalar first), unit norm;
- ``q_A_B`` rotates coordinates of frame B into frame A: ``v_A = q_A_B ⊗ v_B ⊗ q_A_B*``;
- composition reads left to right: ``q_A_C = q_A_B ⊗ q_B_C``.

Every function broadcasts over leading dimensions, so ``(N, 4)`` against ``(4,)`` works. The
functions whose names end in ``_1`` operate on a single quaternion given as plain Python floats;
they exist for the per-sample streaming path, where numpy's per-call overhead would dominate, and
are tested against their vectorised twins.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def as_quat(q: ArrayLike) -> FloatArray:
    """Return ``q`` as a float64 array of shape ``(..., 4)`` (no normalisation)."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"a quaternion array must have shape (..., 4), got {q.shape}")
    return q


def normalize(q: ArrayLike) -> FloatArray:
    """Unit quaternion(s) ``(..., 4)``; a zero quaternion stays zero."""
    q = as_quat(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.divide(q, n, out=np.zeros_like(q), where=n > 0)


def conj(q: ArrayLike) -> FloatArray:
    """Conjugate ``q*``; for a unit quaternion this is the inverse, ``conj(q_A_B) = q_B_A``."""
    q = as_quat(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


inverse = conj


def multiply(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product ``p ⊗ q``, shapes ``(..., 4)`` broadcast together.

    Computed in the Cayley–Dickson form: with ``q = (w + x i) + (y + z i) j = a + b j``,
    ``(a1 + b1 j)(a2 + b2 j) = (a1 a2 − b1 conj(b2)) + (a1 b2 + b1 conj(a2)) j``, four complex
    products on a zero-copy complex view of the arrays.
    """
    p = as_quat(p)
    q = as_quat(q)
    shape = np.broadcast_shapes(p.shape, q.shape)
    P = np.ascontiguousarray(np.broadcast_to(p, shape)).view(np.complex128)
    Q = np.ascontiguousarray(np.broadcast_to(q, shape)).view(np.complex128)
    a1, b1 = P[..., 0], P[..., 1]
    a2, b2 = Q[..., 0], Q[..., 1]
    out = np.empty(shape[:-1] + (2,), dtype=np.complex128)
    out[..., 0] = a1 * a2 - b1 * np.conj(b2)
    out[..., 1] = a1 * b2 + b1 * np.conj(a2)
    return out.view(np.float64)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx), axis=-1)


def rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vector(s) ``v`` ``(..., 3)`` by unit quaternion(s) ``q``: ``q ⊗ v ⊗ q*``.

    With ``q = q_A_B`` and ``v`` in frame B, the result is the same vector in frame A.
    """
    q = as_quat(q)
    v = np.asarray(v, dtype=np.float64)
    w = q[..., :1]
    u = q[..., 1:]
    # v' = v + 2 w (u × v) + 2 u × (u × v)
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def left_matrix(p: ArrayLike) -> FloatArray:
    """``(4, 4)`` matrix L with ``p ⊗ q = L q`` for one quaternion p."""
    w, x, y, z = as_quat(p)
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def right_matrix(r: ArrayLike) -> FloatArray:
    """``(4, 4)`` matrix R with ``q ⊗ r = R q`` for one quaternion r."""
    w, x, y, z = as_quat(r)
    return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Quaternion(s) of a rotation by ``angle`` (rad) about unit vector(s) ``axis`` ``(..., 3)``."""
    axis = np.asarray(axis, dtype=np.float64)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate((np.cos(half) * np.ones(axis.shape[:-1] + (1,)), np.sin(half) * axis), -1)


def from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """Quaternion(s) from rotation vector(s) ``(..., 3)`` (axis times angle, rad)."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(rotvec, axis=-1)
    half = 0.5 * angle
    # sin(half)/angle, continuous at 0 (-> 1/2)
    s = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate((np.cos(half)[..., None], s[..., None] * rotvec), axis=-1)


def to_rotvec(q: ArrayLike) -> FloatArray:
    """Rotation vector(s) ``(..., 3)`` (unit axis times angle in ``[0, π]``, rad) of unit ``q``.

    The inverse of :func:`from_rotvec` and the logarithm map: ``to_rotvec(q) = 2·log(q)``. The
    sign of ``q`` does not matter (``q`` and ``-q`` give the same vector). Accurate for tiny
    angles: below ``1e-12`` of vector part it uses ``2·xyz/w``, the first term of the series.
    """
    q = positive_w(q)
    w = q[..., 0]
    xyz = q[..., 1:]
    n = np.linalg.norm(xyz, axis=-1)
    small = n <= 1e-12
    # angle/n = 2·atan2(n, w)/n, continuous at n -> 0 (-> 2/w)
    scale = np.where(
        small,
        2.0 / np.where(small, w, 1.0),
        2.0 * np.arctan2(n, w) / np.where(small, 1.0, n),
    )
    return scale[..., None] * xyz


def rot_z(delta: ArrayLike) -> FloatArray:
    """Rotation(s) about the vertical z axis by ``delta`` (rad): ``(cos δ/2, 0, 0, sin δ/2)``."""
    half = 0.5 * np.asarray(delta, dtype=np.float64)
    zero = np.zeros_like(half)
    return np.stack((np.cos(half), zero, zero, np.sin(half)), axis=-1)


def angle(q: ArrayLike) -> FloatArray:
    """Rotation angle of ``q`` in rad, in ``[0, π]`` (sign of ``q`` does not matter)."""
    q = as_quat(q)
    vec = np.linalg.norm(q[..., 1:], axis=-1)
    return 2.0 * np.arctan2(vec, np.abs(q[..., 0]))


def relative_angle(q_a: ArrayLike, q_b: ArrayLike) -> FloatArray:
    """Angle (rad) of ``inverse(q_a) ⊗ q_b``: the error of ``q_b`` against the truth ``q_a``."""
    return angle(multiply(conj(q_a), q_b))


def heading(q: ArrayLike) -> FloatArray:
    """Heading (rad) of ``q`` as ``2·atan2(z, w)``: the angle of its closest rotation about z."""
    q = as_quat(q)
    return 2.0 * np.arctan2(q[..., 3], q[..., 0])


def positive_w(q: ArrayLike) -> FloatArray:
    """The same rotation(s) with the sign chosen so that ``w >= 0``."""
    q = as_quat(q)
    return np.where(q[..., :1] < 0, -q, q)


def make_continuous(q: ArrayLike, anchor: ArrayLike | None = None) -> FloatArray:
    """Flip signs along axis 0 so consecutive quaternions of ``(N, 4)`` lie in one hemisphere.

    With ``anchor`` ``(4,)``, the first quaternion is also brought into the anchor's hemisphere
    (continuing a series that ended with it). Returns a new array.
    """
    q = as_quat(q)
    flip = sign_flips(q, anchor)
    return q.copy() if flip is None else np.where(flip[:, None], -q, q)


def sign_flips(q: ArrayLike, anchor: ArrayLike | None = None) -> NDArray[np.bool_] | None:
    """Rows ``(N,)`` of ``q`` ``(N, 4)`` whose sign :func:`make_continuous` flips, or None
    when it flips none (the usual case for the output of a continuous filter)."""
    q = as_quat(q)
    if len(q) == 0:
        return None
    p = q[1:] * q[:-1]
    dots = p[:, 0] + p[:, 1] + p[:, 2] + p[:, 3]
    first = float(np.dot(q[0], anchor)) < 0 if anchor is not None else False
    flips = dots < 0
    if not first and not flips.any():
        return None
    flips = np.concatenate(([first], flips))
    return (np.cumsum(flips) & 1).astype(bool)


def shortest_arc(v_from: ArrayLike, v_to: ArrayLike) -> FloatArray:
    """Quaternion(s) of the smallest rotation taking unit vector ``v_from`` onto ``v_to``."""
    a = np.asarray(v_from, dtype=np.float64)
    b = np.asarray(v_to, dtype=np.float64)
    dot = np.sum(a * b, axis=-1, keepdims=True)
    # a × b = a × (a + b); past 90° a + b is exact where b ≈ −a, a × b loses its digits there
    xyz = np.where(dot >= 0, np.cross(a, b), np.cross(a, a + b))
    s2 = np.sum(xyz * xyz, axis=-1, keepdims=True)
    # w = 1 + cos θ; for θ > 90° as sin²θ / (1 − cos θ), free of the cancellation of 1 + a·b
    w = np.where(dot >= 0, 1.0 + dot, s2 / np.where(dot >= 0, 1.0, 1.0 - dot))
    q = np.concatenate((w, xyz), axis=-1)
    # antiparallel (to rounding): rotate by π about any axis orthogonal to a
    anti = (dot[..., 0] < 0) & (s2[..., 0] < 1e-30)
    if np.any(anti):
        a_anti = np.broadcast_to(a, q.shape[:-1] + (3,))[anti]
        helper = np.where(np.abs(a_anti[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        perp = np.cross(a_anti, helper)
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        q = np.array(q, copy=True)
        q[anti] = np.concatenate((np.zeros((len(perp), 1)), perp), axis=-1)
    return normalize(q)


# --- single-quaternion twins for the per-sample (streaming) path -------------------------------


def multiply_1(
    pw: float, px: float, py: float, pz: float, qw: float, qx: float, qy: float, qz: float
) -> tuple[float, float, float, float]:
    """``p ⊗ q`` for one quaternion pair given as floats; twin of :func:`multiply`."""
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def rotate_1(
    w: float, x: float, y: float, z: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """``q ⊗ v ⊗ q*`` for one quaternion and vector given as floats; twin of :func:`rotate`."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def slerp(q0: ArrayLike, q1: ArrayLike, f: ArrayLike) -> FloatArray:
    """Spherical linear interpolation from ``q0`` (``f = 0``) to ``q1`` (``f = 1``), short way."""
    q0 = as_quat(q0)
    q1 = as_quat(q1)
    f = np.asarray(f, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-9
    safe = np.where(small, 1.0, sin_theta)
    w0 = np.where(small, 1.0 - f, np.sin((1.0 - f) * theta) / safe)
    w1 = np.where(small, f, np.sin(f * theta) / safe)
    return normalize(w0 * q0 + w1 * q1)


def resample(t_src: ArrayLike, q_src: ArrayLike, t_dst: ArrayLike) -> FloatArray:
    """Slerp a quaternion series ``(M, 4)`` sampled at ``t_src`` (s, increasing) onto ``t_dst``.

    Samples of ``t_dst`` outside ``t_src``, or between two source samples of which one is NaN,
    come out NaN.
    """
    t_src = np.asarray(t_src, dtype=np.float64)
    q_src = as_quat(q_src)
    t_dst = np.asarray(t_dst, dtype=np.float64)
    i = np.clip(np.searchsorted(t_src, t_dst, side="right") - 1, 0, len(t_src) - 2)
    span = t_src[i + 1] - t_src[i]
    f = (t_dst - t_src[i]) / span
    fc = np.clip(f, 0.0, 1.0)
    out = slerp(q_src[i], q_src[i + 1], fc)
    # a sample that coincides with a source sample takes it as it is
    out = np.where(
        (fc >= 1.0)[:, None], q_src[i + 1], np.where((fc <= 0.0)[:, None], q_src[i], out)
    )
    nan_lo = np.isnan(q_src[i]).any(-1) & (fc < 1.0)
    nan_hi = np.isnan(q_src[i + 1]).any(-1) & (fc > 0.0)
    outside = (f < -1e-9) | (f > 1 + 1e-9)
    out[nan_lo | nan_hi | outside] = np.nan
    return out


# --- additions for joint-axis estimation (axes.py) ----------------------------------------------


def to_matrix(q: ArrayLike) -> FloatArray:
    """Rotation matrix/matrices ``(..., 3, 3)`` of unit quaternion(s) ``q`` ``(..., 4)``.

    With ``q = q_A_B`` the matrix is ``R_A_B``: ``v_A = R_A_B @ v_B``, the same map as
    :func:`rotate`. The sign of ``q`` does not matter.
    """
    q = as_quat(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    rows = (
        (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)),
        (2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)),
        (2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)),
    )
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def mean_blocks(q: ArrayLike, size: int) -> FloatArray:
    """Average of consecutive blocks of ``size`` quaternions of ``(N, 4)``: ``(N // size, 4)``.

    Each block is brought into the hemisphere of its first quaternion, summed and normalised (the
    chordal mean, accurate for the small rotations within a short block). A trailing partial block
    is dropped; a block with a NaN gives NaN.
    """
    q = as_quat(q)
    m = len(q) // size
    blocks = q[: m * size].reshape(m, size, 4)
    flip = (blocks * blocks[:, :1]).sum(axis=-1) < 0.0
    s = np.where(flip[..., None], -blocks, blocks).sum(axis=1)
    return s / np.sqrt((s * s).sum(axis=-1, keepdims=True))
