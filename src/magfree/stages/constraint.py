"""The hinge constraint as a function of the heading offset δ.

Notation (``docs/conventions.md``): ``q1 = q_E1_S1`` and ``q2 = q_E2_S2`` are the 6D
orientations, ``j1`` (in S1) and ``j2`` (in S2) the hinge axis, ``q_E1_E2 = R_z(δ)``.

Eq. (1): ``q_S1_S2(δ) = inverse(q1) ⊗ R_z(δ) ⊗ q2``.

For a hinge, ``q_S1_S2`` maps ``j2`` onto ``j1``. Written in E1 this is
``a = R_z(δ) b`` with ``a = q1 j1 q1*`` (axis of segment 1 in E1) and ``b = q2 j2 q2*``
(axis of segment 2 in E2). The vertical components agree for any δ; the horizontal ones fix δ:
with ``a_h = a_x + i a_y`` and ``b_h = b_x + i b_y`` the constraint reads ``a_h = e^{iδ} b_h``,
so each sample measures ``z = a_h · conj(b_h) = |a_h||b_h| e^{iδ}``: its argument is δ and its
magnitude, the product of the horizontal projections, is how well that sample observes δ (zero
when the hinge axis is vertical).

The paper's residuals (eq. 2) are the second and third angles of the decomposition
``q_H1_H2 = R_x(α) ⊗ R_y(β) ⊗ R_z(γ)`` of the relative orientation of two hinge frames whose x
axes are ``j1`` and ``j2``; α is the joint angle and β, γ vanish for a perfect hinge. For small
residuals ``β² + γ²`` equals the squared angle between ``q_S1_S2 j2`` and ``j1``, whose chord
form ``|a - R_z(δ) b|² = |a_h|² + |b_h|² - 2 Re(e^{-iδ} z)`` is minimised over a window in closed
form by ``δ = arg Σ z`` — the global minimum that starts the Gauss-Newton refinement of eq. (3).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import quat
from ..inputs.validate import unit_axis as unit_axis  # checked axes: the input rule's
from . import _blocks

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_EX = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class HingeFrames:
    """Constant rotations from the sensor frames to hinge frames whose x axis is the joint axis.

    Attributes
    ----------
    q_S1_H1, q_S2_H2 : (4,) arrays
        ``q_S1_H1`` maps e_x onto ``axis1`` (in S1), ``q_S2_H2`` maps e_x onto ``axis2`` (in S2).
        They fix the zero of the joint angle.
    """

    q_S1_H1: FloatArray
    q_S2_H2: FloatArray

    @classmethod
    def from_axes(cls, axis1: FloatArray, axis2: FloatArray) -> HingeFrames:
        """Hinge frames by the smallest rotation of e_x onto each axis."""
        return cls(quat.shortest_arc(_EX, axis1), quat.shortest_arc(_EX, axis2))

    @cached_property
    def axis_frames(self) -> tuple[FloatArray, FloatArray]:
        """``q_S1_M1``, ``q_S2_M2``: frames whose z axis is the joint axis.

        An axis frame M is the hinge frame H with its axes relabelled so that z is the joint
        axis: ``q_S_M = q_S_H ⊗ p`` with ``p`` the rotation by 120° about (1, 1, 1), which
        takes e_z to e_x (and e_x to e_y, e_y to e_z). So ``q_H1_H2 = p ⊗ q_M1_M2 ⊗ p*``: the
        hinge quaternion ``(w, x, y, z)`` is ``(w, z', x', y')`` of ``q_M1_M2``.
        """
        return (
            quat.multiply(self.q_S1_H1, AXIS_RELABEL),
            quat.multiply(self.q_S2_H2, AXIS_RELABEL),
        )

    @cached_property
    def hinge_map(self) -> FloatArray:
        """``(4, 4)`` matrix M with ``q_H1_H2 = M q_S1_S2``.

        ``q_H1_H2 = inverse(q_S1_H1) ⊗ q_S1_S2 ⊗ q_S2_H2`` is the relative orientation of the
        hinge frames, a constant linear map of ``q_S1_S2``.
        """
        return quat.left_matrix(quat.conj(self.q_S1_H1)) @ quat.right_matrix(self.q_S2_H2)

    @cached_property
    def pair_matrices(self) -> tuple[FloatArray, FloatArray]:
        """:func:`pair_matrix` of the :attr:`axis_frames`."""
        q_S1_M1, q_S2_M2 = self.axis_frames
        return pair_matrix(q_S1_M1), pair_matrix(q_S2_M2)


AXIS_RELABEL = np.array([0.5, 0.5, 0.5, 0.5])  # 120° about (1, 1, 1): e_x → e_y → e_z → e_x


def pair_matrix(q_S_M: FloatArray) -> FloatArray:
    """``(4, 4)`` matrix F with ``q @ F.T = (w', z', x', y')`` of ``q' = q ⊗ q_S_M``.

    Read as two complex numbers per row, ``A = w' + i z'`` and ``B = x' + i y'``: the
    Cayley–Dickson form ``q' = A + B i`` over the complex numbers spanned by 1 and k, in which
    rotations about z are complex scalars (:func:`axis_pairs`).
    """
    return quat.right_matrix(q_S_M)[[0, 3, 1, 2]]


def axis_pairs(q_E_S: FloatArray, F: FloatArray) -> ComplexArray:
    """``(A, B)`` of ``q_E_S ⊗ q_S_M`` as rows ``(2, N)`` complex (:func:`pair_matrix` ``F``).

    Rows, not columns, so that the complex arithmetic after runs on contiguous arrays.
    """
    n = len(q_E_S)
    out = np.empty((2, n), dtype=np.complex128)
    FA, FB = F[:2].T.copy(), F[2:].T.copy()
    for sl in _blocks.slices(n):
        q = q_E_S[sl]
        np.matmul(q, FA, out=out[0, sl].view(np.float64).reshape(-1, 2))
        np.matmul(q, FB, out=out[1, sl].view(np.float64).reshape(-1, 2))
    return out


def axis_in_reference(q_E_S: FloatArray, axis_S: FloatArray) -> FloatArray:
    """The joint axis ``(N, 3)`` in the sensor's 6D reference frame E.

    ``q_E_S ⊗ axis_S ⊗ q_E_S*``.
    """
    return quat.rotate(q_E_S, axis_S)


def heading_measurement(a_E1: FloatArray, b_E2: FloatArray) -> ComplexArray:
    """Per-sample heading measurement ``z = a_h · conj(b_h)`` ``(N,)``, complex.

    ``arg z`` is the heading offset that aligns the two axes at this sample and ``|z|`` its
    observability weight (product of the axes' horizontal projections, 0..1).
    """
    ax, ay, bx, by = a_E1[..., 0], a_E1[..., 1], b_E2[..., 0], b_E2[..., 1]
    z = np.empty(ax.shape, dtype=np.complex128)
    # in real arithmetic: a complex product may round differently (fused multiply-add)
    z.real = ax * bx + ay * by
    z.imag = ay * bx - ax * by
    return z


def heading_measurement_pairs(C1: ComplexArray, C2: ComplexArray) -> ComplexArray:
    """:func:`heading_measurement` from the :func:`axis_pairs` of the two sensors ``(N,)``.

    For a unit quaternion ``A + B i`` (``A = w + i z``, ``B = x + i y``) the horizontal part of
    ``q ⊗ e_z ⊗ q*``, as ``x + i y``, is ``-2i A B``. In the axis frames the joint axis is e_z,
    so ``a_h = -2i A1 B1``, ``b_h = -2i A2 B2`` and ``z = a_h conj(b_h) = 4 (A1 B1) conj(A2 B2)``.
    """
    n = C1.shape[1]
    z = np.empty(n, dtype=np.complex128)
    for sl in _blocks.slices(n):
        h2 = C2[0, sl] * C2[1, sl]
        np.multiply(C1[0, sl], C1[1, sl], out=z[sl])
        z[sl] *= np.conj(h2, out=h2)
    z *= 4.0
    return z


def hinge_quat_parts(
    q_E1_S1: FloatArray, q_E2_S2: FloatArray, frames: HingeFrames
) -> tuple[FloatArray, FloatArray]:
    """Split ``q_H1_H2(δ) = cos(δ/2)·A + sin(δ/2)·B`` into its two δ-free parts ``(N, 4)``.

    With ``P = inverse(q_E1_S1 ⊗ q_S1_H1)`` and ``Q = q_E2_S2 ⊗ q_S2_H2``,
    ``q_H1_H2 = P ⊗ R_z(δ) ⊗ Q`` (eq. 1 in hinge frames), ``A = P ⊗ Q`` and ``B = P ⊗ k ⊗ Q``.
    """
    P = quat.conj(quat.multiply(q_E1_S1, frames.q_S1_H1))
    Q = quat.multiply(q_E2_S2, frames.q_S2_H2)
    A = quat.multiply(P, Q)
    B = quat.multiply(P, quat.multiply(np.array([0.0, 0.0, 0.0, 1.0]), Q))
    return A, B


def euler_xyz(q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Intrinsic x-y-z angles ``(α, β, γ)`` of ``q = R_x(α) ⊗ R_y(β) ⊗ R_z(γ)``, rad.

    α, γ in (-π, π], β in [-π/2, π/2].
    """
    w, x, y, z = np.moveaxis(q, -1, 0)
    alpha = np.arctan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))
    beta = np.arcsin(np.clip(2.0 * (x * z + w * y), -1.0, 1.0))
    gamma = np.arctan2(2.0 * (w * z - x * y), 1.0 - 2.0 * (y * y + z * z))
    return alpha, beta, gamma


def residuals(
    A: FloatArray, B: FloatArray, delta: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Residuals β, γ of eq. (2) at heading offset(s) ``delta`` and their derivatives in δ.

    Parameters
    ----------
    A, B : (..., 4) arrays
        From :func:`hinge_quat_parts`.
    delta : array broadcastable to ``A.shape[:-1]``
        Heading offset, rad.

    Returns
    -------
    beta, gamma, dbeta, dgamma : arrays of the broadcast shape
        β, γ in rad and their derivatives ∂β/∂δ, ∂γ/∂δ (dimensionless).
    """
    half = 0.5 * np.asarray(delta, dtype=np.float64)[..., None]
    c = np.cos(half)
    s = np.sin(half)
    q = c * A + s * B
    dq = 0.5 * (c * B - s * A)
    w, x, y, z = np.moveaxis(q, -1, 0)
    dw, dx, dy, dz = np.moveaxis(dq, -1, 0)
    # β = asin(u), u = 2(xz + wy)
    u = np.clip(2.0 * (x * z + w * y), -1.0, 1.0)
    du = 2.0 * (dx * z + x * dz + dw * y + w * dy)
    beta = np.arcsin(u)
    dbeta = du / np.sqrt(np.maximum(1.0 - u * u, 1e-12))
    # γ = atan2(n, d), n = 2(wz - xy), d = 1 - 2(y² + z²)
    n = 2.0 * (w * z - x * y)
    d = 1.0 - 2.0 * (y * y + z * z)
    dn = 2.0 * (dw * z + w * dz - dx * y - x * dy)
    dd = -4.0 * (y * dy + z * dz)
    gamma = np.arctan2(n, d)
    dgamma = (d * dn - n * dd) / np.maximum(n * n + d * d, 1e-24)
    return beta, gamma, dbeta, dgamma
