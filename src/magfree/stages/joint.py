"""The joint: relative orientation by eq. (1), joint angle and constraint residual."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .. import quat
from . import _blocks, constraint

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def relative_orientation(q_E1_S1: FloatArray, q_E2_S2: FloatArray, delta: FloatArray) -> FloatArray:
    """Eq. (1): ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2``, shape ``(N, 4)``.

    Computed as :func:`hinge_outputs` does, with the sensor frames themselves as axis frames
    (no joint angle or residual).

    Parameters
    ----------
    q_E1_S1, q_E2_S2 : (N, 4) arrays
        6D orientations of the two sensors.
    delta : (N,) array
        Heading offset, rad.
    """
    q1 = np.asarray(q_E1_S1, dtype=np.float64)
    q2 = np.asarray(q_E2_S2, dtype=np.float64)
    half = 0.5 * np.asarray(delta, dtype=np.float64)
    n = len(q1)
    q_rel = np.empty((n, 4))
    KP, KQ = _split(_TO_WXYZ)
    for sl in _blocks.slices(n):  # everything per block: no chunk-sized temporaries
        C1 = constraint.axis_pairs(q1[sl], _PAIRS_OF_S)
        C2 = constraint.axis_pairs(q2[sl], _PAIRS_OF_S)
        e = np.cos(half[sl]) + 1j * np.sin(half[sl])  # faster than np.exp(1j * half)
        P, Q = _eq1_pairs(C1[0], C1[1], C2[0], C2[1], e)
        _to_quat(P, Q, KP, KQ, q_rel[sl])
    return q_rel


def pair_map(frames: constraint.HingeFrames) -> FloatArray:
    """``(4, 4)`` matrix K with ``q_S1_S2 = K (w, z, x, y)`` of ``q_M1_M2`` (axis frames).

    ``q_S1_S2 = q_S1_M1 ⊗ q_M1_M2 ⊗ inverse(q_S2_M2)`` (:attr:`HingeFrames.axis_frames`).
    """
    q_S1_M1, q_S2_M2 = frames.axis_frames
    return quat.left_matrix(q_S1_M1) @ quat.right_matrix(quat.conj(q_S2_M2)) @ _TO_WXYZ


def hinge_outputs(
    C1: ComplexArray, C2: ComplexArray, e: ComplexArray, K: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Eq. (1), the joint angle and the residual, from the sensors' :func:`~constraint.axis_pairs`.

    In the axis frames (z = joint axis) ``R_z(δ)`` is the complex scalar ``e = exp(i δ/2)``
    and, with ``q' = A + B i``, eq. (1) reads ``q_M1_M2 = conj(q1') ⊗ e ⊗ q2' = P + Q i`` with
    ``P = e conj(A1) A2 + conj(e) B1 conj(B2)`` and ``Q = e conj(A1) B2 − conj(e) B1 conj(A2)``.
    As ``q_H1_H2 = (w, z, x, y)`` of ``q_M1_M2``, the first angle of
    ``q_H1_H2 = R_x(α) ⊗ R_y(β) ⊗ R_z(γ)`` is ``α = arg(P² − Q²)`` and the residual (angle
    between the two axes) is ``2 asin |Q|``.

    Parameters
    ----------
    C1, C2 : (2, N) complex arrays
        :func:`constraint.axis_pairs` of ``q_E1_S1`` and ``q_E2_S2``.
    e : (N,) complex array
        ``exp(i δ/2)`` of the heading offset (callers whose δ is constant over stretches of
        samples compute it once per stretch).
    K : (4, 4) array
        :func:`pair_map` of the hinge frames.

    Returns
    -------
    q_S1_S2 : (N, 4) array
    joint_angle, residual : (N,) arrays
        rad, as :func:`angle_and_residual` (no reference pose).
    """
    n = len(e)
    q_rel = np.empty((n, 4))
    alpha = np.empty(n)
    res = np.empty(n)
    KP, KQ = _split(K)
    for sl in _blocks.slices(n):
        P, Q = _eq1_pairs(C1[0, sl], C1[1, sl], C2[0, sl], C2[1, sl], e[sl])
        d = P * P
        d -= Q * Q
        np.arctan2(d.imag, d.real, out=alpha[sl])
        r = np.abs(Q)
        np.arcsin(np.minimum(r, 1.0, out=r), out=res[sl])
        _to_quat(P, Q, KP, KQ, q_rel[sl])
    res *= 2.0
    return q_rel, alpha, res


_TO_WXYZ = np.eye(4)[[0, 2, 3, 1]]  # (w, x, y, z) from (w, z, x, y)
_PAIRS_OF_S = constraint.pair_matrix(np.array([1.0, 0.0, 0.0, 0.0]))  # the sensor frame itself


def _eq1_pairs(
    A1: ComplexArray, B1: ComplexArray, A2: ComplexArray, B2: ComplexArray, e: ComplexArray
) -> tuple[ComplexArray, ComplexArray]:
    """Eq. (1) for one block in Cayley–Dickson pairs: ``P + Q i = conj(q1') ⊗ e ⊗ q2'``."""
    ca1 = np.conj(A1)
    b1e = np.conj(e)
    b1e *= B1
    P = ca1 * A2
    P *= e
    P += b1e * np.conj(B2)
    Q = ca1 * B2
    Q *= e
    Q -= b1e * np.conj(A2)
    return P, Q


def _split(K: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The columns of K acting on P and on Q, transposed for a right product."""
    return K[:, :2].T.copy(), K[:, 2:].T.copy()


def _to_quat(
    P: ComplexArray, Q: ComplexArray, KP: FloatArray, KQ: FloatArray, out: FloatArray
) -> None:
    """``out = K (P, Q)``: the pairs as a quaternion ``(k, 4)`` in the frames of K."""
    np.matmul(P.view(np.float64).reshape(-1, 2), KP, out=out)
    out += Q.view(np.float64).reshape(-1, 2) @ KQ


def hinge_map(axis1: FloatArray, axis2: FloatArray) -> FloatArray:
    """``(4, 4)`` matrix M with ``q_H1_H2 = M q_S1_S2``.

    ``q_H1_H2 = inverse(q_S1_H1) ⊗ q_S1_S2 ⊗ q_S2_H2`` is the relative orientation of the hinge
    frames (x axis = joint axis, :class:`constraint.HingeFrames`), a constant linear map of
    ``q_S1_S2``.
    """
    return constraint.HingeFrames.from_axes(axis1, axis2).hinge_map


def project_onto_hinge(
    q_S1_S2: FloatArray, axis1: FloatArray, axis2: FloatArray, hinge: FloatArray | None = None
) -> FloatArray:
    """Each ``q_S1_S2`` ``(N, 4)`` projected onto the hinge: the hinge rotation by its own angle.

    A hinge's relative orientation maps ``axis2`` onto ``axis1`` exactly; in the hinge frames
    (:func:`hinge_map`) it is a pure rotation about x, ``q_H1_H2 = R_x(θ)``. A tracked
    ``q_H1_H2 = R_x(α) ⊗ R_y(β) ⊗ R_z(γ)`` has the joint angle α (:func:`joint_angle`) and the
    residual rotation ``R_y(β) ⊗ R_z(γ)``; the projection keeps ``R_x(α)`` and drops the
    residual (mapped back: ``inverse(M)·R_x(α)``, in the sign of the input), as the two-axis
    joint's model drops γ (:meth:`magfree.stages.two_axis.TwoAxisJoint.model_quat`). So the
    joint angle of the projection is α itself. It removes what the sensors do beyond the hinge
    (soft-tissue wobble, mounting offset, but also real play of a joint and the misfit of axes
    that are off); within second order in the residual it is the nearest hinge rotation (the
    twist). NaN rows stay NaN. ``hinge``: :func:`hinge_map` of the axes, when the caller keeps
    it (building it costs more than projecting a thousand samples).
    """
    if hinge is None:
        hinge = hinge_map(np.asarray(axis1, dtype=np.float64), np.asarray(axis2, dtype=np.float64))
    w, x, y, z = hinge @ np.asarray(q_S1_S2, dtype=np.float64).T  # q_H1_H2, as rows
    half = np.arctan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))  # α (joint_angle)
    half *= 0.5
    c, s = np.cos(half), np.sin(half)
    sign = np.where(c * w + s * x < 0, -1.0, 1.0)  # the input's sign
    c *= sign
    s *= sign
    return c[:, None] * hinge[0] + s[:, None] * hinge[1]  # inverse(M)·R_x(α)


def joint_angle(
    q_S1_S2: FloatArray,
    axis1: FloatArray,
    axis2: FloatArray,
    reference_quat_rel: FloatArray | None = None,
) -> FloatArray:
    """Joint angle (rad, in (-π, π]): first angle of the decomposition used by the constraint.

    ``q_H1_H2 = R_x(α) ⊗ R_y(β) ⊗ R_z(γ)`` (:func:`hinge_map`). With ``reference_quat_rel`` the
    angle is counted from that pose: ``α - α_ref``.
    """
    return angle_and_residual(q_S1_S2, axis1, axis2, reference_quat_rel)[0]


def angle_and_residual(
    q_S1_S2: FloatArray,
    axis1: FloatArray,
    axis2: FloatArray,
    reference_quat_rel: FloatArray | None = None,
    hinge: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """:func:`joint_angle` and :func:`residual` together, from one hinge-frame product.

    ``hinge``: :func:`hinge_map` of the axes, when the caller keeps it.
    """
    M = hinge_map(axis1, axis2) if hinge is None else hinge
    n = len(q_S1_S2)
    alpha = np.empty(n)
    res = np.empty(n)
    for sl in _blocks.slices(n):
        _angle_and_residual_into(M @ q_S1_S2[sl].T, alpha[sl], res[sl])
    if reference_quat_rel is not None:
        ref = np.asarray(reference_quat_rel)[None, :]
        alpha_ref = angle_and_residual(ref, axis1, axis2, hinge=M)[0][0]
        alpha = np.angle(np.exp(1j * (alpha - alpha_ref)))
    return alpha, res


def _angle_and_residual_into(q_H1_H2: FloatArray, alpha: FloatArray, res: FloatArray) -> None:
    """Joint angle and residual (rad) of hinge-frame orientations given as rows ``(4, k)``."""
    w, x, y, z = q_H1_H2
    # first angle of R_x(α) ⊗ R_y(β) ⊗ R_z(γ) (constraint.euler_xyz)
    np.arctan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y), out=alpha)
    # residual: angle between q e_x q* and e_x; |q e_x q* − e_x| = 2 sqrt(y² + z²) for unit q,
    # so the angle is 2 asin(sqrt(y² + z²)), accurate also for tiny residuals
    r = np.sqrt(y * y + z * z)
    np.arcsin(np.minimum(r, 1.0, out=r), out=res)
    res *= 2.0


def residual(q_S1_S2: FloatArray, axis1: FloatArray, axis2: FloatArray) -> FloatArray:
    """Constraint residual (rad): angle between ``q_S1_S2 · axis2`` and ``axis1``, ``(N,)``.

    In hinge frames this is the angle between ``q_H1_H2 · e_x`` and ``e_x``, computed as
    ``2·asin(|q_H1_H2 · e_x − e_x| / 2)``, accurate also for tiny residuals.
    """
    return angle_and_residual(q_S1_S2, axis1, axis2)[1]


# --- per-sample twin for the streaming tracker (plain floats; tested against the above) --------


def relative_orientation_1(
    q1: tuple[float, float, float, float], q2: tuple[float, float, float, float], delta: float
) -> tuple[float, float, float, float]:
    """Eq. (1) of one sample: ``q_S1_S2 = inverse(q1) ⊗ R_z(δ) ⊗ q2``, 4 floats.

    Twin of :func:`relative_orientation` (any joint type: δ is the only joint-free input).
    """
    w1, x1, y1, z1 = q1
    w2, x2, y2, z2 = q2
    c, s = math.cos(0.5 * delta), math.sin(0.5 * delta)  # R_z(δ) ⊗ q2, then eq. (1)
    return quat.multiply_1(
        w1, -x1, -y1, -z1, c * w2 - s * z2, c * x2 - s * y2, c * y2 + s * x2, c * z2 + s * w2
    )


def angle_and_residual_1(
    q_rel: tuple[float, float, float, float], M: tuple[tuple[float, ...], ...]
) -> tuple[float, float]:
    """Joint angle and residual (rad) of one ``q_S1_S2``; ``M`` is :func:`hinge_map` as tuples.

    Twin of :func:`joint_angle` and :func:`residual`.
    """
    qw, qx, qy, qz = q_rel
    w, x, y, z = (r[0] * qw + r[1] * qx + r[2] * qy + r[3] * qz for r in M)
    alpha = math.atan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))
    return alpha, 2.0 * math.asin(min(1.0, math.sqrt(y * y + z * z)))


def project_onto_hinge_1(
    q_rel: tuple[float, float, float, float], M: tuple[tuple[float, ...], ...]
) -> tuple[float, float, float, float]:
    """One ``q_S1_S2`` projected onto the hinge; ``M`` is :func:`hinge_map` as tuples.

    Twin of :func:`project_onto_hinge`: ``inverse(M)·R_x(α)`` in the sign of the input.
    """
    qw, qx, qy, qz = q_rel
    (a0, a1, a2, a3), (b0, b1, b2, b3), (c0, c1, c2, c3), (d0, d1, d2, d3) = M
    w = a0 * qw + a1 * qx + a2 * qy + a3 * qz  # q_H1_H2 = M q_S1_S2
    x = b0 * qw + b1 * qx + b2 * qy + b3 * qz
    y = c0 * qw + c1 * qx + c2 * qy + c3 * qz
    z = d0 * qw + d1 * qx + d2 * qy + d3 * qz
    half = 0.5 * math.atan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))
    c, s = math.cos(half), math.sin(half)
    if c * w + s * x < 0:
        c, s = -c, -s
    return (c * a0 + s * b0, c * a1 + s * b1, c * a2 + s * b2, c * a3 + s * b3)
