"""The two-axis (2-DoF) joint constraint of one pair of axes, built once: the sibling of ``Hinge``.

Model (``docs/conventions.md``, "Two-degree-of-freedom joints"): with ``j1`` fixed in S1, ``j2``
fixed in S2 and a zero pose ``q_ref`` (the identity without one),

    ``q_S1_S2 = R(j1, α) ⊗ q_ref ⊗ R(j2, β)``,

a universal joint when ``j1 ⊥ j2' = q_ref j2`` (wrist, ankle, finger MCP; two hinges in series
whose middle segment carries no sensor). ``j2`` seen from S1 is ``R(j1, α) j2'``, and a rotation
about ``j1`` keeps its angle to ``j1``: the constraint is ``j1 · (q_S1_S2 j2) = c0 = j1 · j2'``.

Heading. With ``a = q_E1_S1 j1`` (in E1), ``b = q_E2_S2 j2`` (in E2) and ``q_E1_E2 = R_z(δ)``,
``R_z(δ) b`` is ``j2`` in E1, so each sample gives one scalar equation in δ (the reference [4]
of the paper; eq. 1 of the paper gives ``q_S1_S2`` from δ as for the hinge):

    ``r_k(δ) = a_k · R_z(δ) b_k − c0 = Re(e^{iδ} w_k) + d_k``,
    ``w_k = b_h,k · conj(a_h,k)``, ``d_k = a_z,k b_z,k − c0``

(``x_h = x_x + i x_y``). Unlike the hinge's direction match, one sample has two roots in δ;
only varied motion makes the root unique. ``|w_k|`` (product of the horizontal projections of
the two axes) is how much a sample can say about δ: nothing when both axes are vertical.

Window statistics. Over a window with weights ``ω_k`` the cost ``J(δ) = Σ ω r²`` is a
trigonometric polynomial of order 2,

    ``J(δ) = ½ S1 + ½ Re(e^{2iδ} S2) + 2 Re(e^{iδ} T) + U``,
    ``S1 = Σ ω |w|²``, ``S2 = Σ ω w²``, ``T = Σ ω d w``, ``U = Σ ω d²``,

so four numbers per window (:class:`WindowSums`) give the cost, its gradient
``J' = −Im(e^{2iδ} S2) − 2 Im(e^{iδ} T)`` and its Gauss-Newton curvature
``Σ ω (∂r/∂δ)² = ½ (S1 − Re(e^{2iδ} S2))`` at any δ, in closed form.

Angles. In the joint frame G (x = ``j1``, y = ``n = j2' × j1 / |j2' × j1|``, z = x × y) the
relative orientation ``q = q_S1_S2 ⊗ conj(q_ref)`` is, exactly for any rotation,
``q_G ⊗ R_y(φ) = R_x(α) ⊗ R_y(γ + φ) ⊗ R_z(β)`` with ``φ = atan2(c0, √(1 − c0²))`` (0 for a
universal joint): α about ``j1``, β about ``j2``, and γ, the rotation about ``n`` that changes
the angle between the two axes, is the residual (0 for a perfect joint). Its gimbal lock is at
``γ + φ = ±90°``, where the model would have the two axes parallel — far outside a joint that
fits the model. β near ±90° (the case that locks the usual x-y-z Euler angles of a wrist) is
no special case here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .. import quat
from . import _blocks, constraint, joint
from .heading import _row_sums

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
BoolArray = NDArray[np.bool_]
Quat1 = tuple[float, float, float, float]

MIN_AXES_ANGLE_DEG = 10.0
"""Smallest angle between ``j1`` and ``j2' = q_ref j2`` accepted; closer, the joint is a hinge."""


@dataclass(frozen=True)
class WindowSums:
    """The four statistics of the 2-DoF cost per window, arrays ``(M,)`` (see module docstring).

    Attributes
    ----------
    S1 : (M,) float array
        ``Σ ω |w|²``.
    S2, T : (M,) complex arrays
        ``Σ ω w²``, ``Σ ω d w``.
    U : (M,) float array
        ``Σ ω d²``.
    """

    S1: FloatArray
    S2: ComplexArray
    T: ComplexArray
    U: FloatArray

    def __len__(self) -> int:
        return len(self.S1)

    def total(self) -> tuple[float, complex, complex, float]:
        """The sums of all windows (the cost of their union), as plain numbers."""
        return (
            float(self.S1.sum()),
            complex(self.S2.sum()),
            complex(self.T.sum()),
            float(self.U.sum()),
        )


@dataclass(frozen=True)
class AngleSums:
    """Window statistics from which :class:`WindowSums` follow at any ``c`` (arrays ``(M,)``).

    With ``p = a_z b_z`` (so ``d = p − c``): ``T(c) = Tp − c·Tw`` and
    ``U(c) = Upp − 2c·Up + c²·Uo``; ``S1``, ``S2`` do not depend on ``c``. One pass over the
    samples serves every candidate angle between the axes (:mod:`magfree.stages.two_axis_angle`).

    Attributes
    ----------
    S1, S2 : (M,) float, complex arrays
        As in :class:`WindowSums`.
    Tp, Tw : (M,) complex arrays
        ``Σ ω p w``, ``Σ ω w``.
    Upp, Up, Uo : (M,) float arrays
        ``Σ ω p²``, ``Σ ω p``, ``Σ ω`` (over samples that measure).
    """

    S1: FloatArray
    S2: ComplexArray
    Tp: ComplexArray
    Tw: ComplexArray
    Upp: FloatArray
    Up: FloatArray
    Uo: FloatArray

    def __len__(self) -> int:
        return len(self.S1)

    def at(self, c: float) -> WindowSums:
        """The :class:`WindowSums` of the constraint with ``c0 = c``."""
        return WindowSums(
            self.S1, self.S2, self.Tp - c * self.Tw, self.Upp - 2.0 * c * self.Up + c * c * self.Uo
        )

    def window_range(self, a: int, b: int) -> AngleSums:
        """The windows ``a:b``."""
        return AngleSums(*(getattr(self, f)[a:b] for f in self.__dataclass_fields__))

    def grouped(self, g: int) -> AngleSums:
        """The sums of ``g`` consecutive windows each (a trailing partial group left out)."""
        m = len(self) // g

        def rows(x: NDArray) -> NDArray:
            return _row_sums(x[: m * g].reshape(m, g))

        return AngleSums(*(rows(getattr(self, f)) for f in self.__dataclass_fields__))


class TwoAxisJoint:
    """A two-axis joint, ``q_S1_S2 = R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)``.

    Parameters
    ----------
    axis1 : (3,) array_like
        First axis, fixed in S1 (unit).
    axis2 : (3,) array_like
        Second axis, fixed in S2 (unit).
    reference_quat_rel : (4,) array_like, optional
        ``q_ref``: the pose ``q_S1_S2`` (w, x, y, z) at α = β = 0; the identity when omitted.

    Raises
    ------
    ValueError
        When ``axis1`` and ``q_ref axis2`` are (nearly) parallel: that joint is a hinge.

    Attributes
    ----------
    axis1, axis2 : (3,) arrays
    axis2_zero : (3,) array
        ``j2' = q_ref axis2``: the second axis in S1 at α = β = 0.
    c0 : float
        ``j1 · j2'``, the cosine of the constant angle between the two axes (0: universal joint).
    angle_map : (4, 4) array
        ``M`` with ``q_G ⊗ R_y(φ) = M q_S1_S2`` (module docstring): the input of the angles.
    """

    dof = 2

    def __init__(
        self, axis1: ArrayLike, axis2: ArrayLike, reference_quat_rel: ArrayLike | None = None
    ) -> None:
        self.axis1 = np.asarray(axis1, dtype=np.float64)
        self.axis2 = np.asarray(axis2, dtype=np.float64)
        q_ref = quat.IDENTITY if reference_quat_rel is None else quat.as_quat(reference_quat_rel)
        self.reference_quat_rel = None if reference_quat_rel is None else q_ref
        self.axis2_zero = quat.rotate(q_ref, self.axis2)
        self.c0 = float(np.clip(self.axis1 @ self.axis2_zero, -1.0, 1.0))
        angle = math.degrees(math.acos(abs(self.c0)))
        if angle < MIN_AXES_ANGLE_DEG:
            raise ValueError(
                f"axis1/axis2: the two axes are {angle:.1f}° from parallel (at least "
                f"{MIN_AXES_ANGLE_DEG:g}° needed): that joint is a hinge, track it with dof=1"
            )
        self.s0 = math.sqrt(1.0 - self.c0 * self.c0)
        n = np.cross(self.axis2_zero, self.axis1)
        n /= np.linalg.norm(n)
        g = Rotation.from_matrix(np.column_stack((self.axis1, n, np.cross(self.axis1, n))))
        x, y, z, w = g.as_quat()
        q_S1_G = np.array([w, x, y, z])
        self.phi = math.atan2(self.c0, self.s0)
        r_phi = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), self.phi)
        # q_G ⊗ R_y(φ) = conj(g) ⊗ q_S1_S2 ⊗ conj(q_ref) ⊗ g ⊗ R_y(φ): a constant linear map
        right = quat.multiply(quat.multiply(quat.conj(q_ref), q_S1_G), r_phi)
        self.angle_map = quat.left_matrix(quat.conj(q_S1_G)) @ quat.right_matrix(right)
        self._M = tuple(tuple(r) for r in self.angle_map.tolist())
        # frames whose z axis is each joint axis: there the measurement and eq. (1) are a few
        # complex products per sample, as for the hinge (constraint.axis_pairs)
        frames = constraint.HingeFrames.from_axes(self.axis1, self.axis2)
        self._F1, self._F2 = frames.pair_matrices
        self._K = joint.pair_map(frames)
        self._j1 = tuple(self.axis1.tolist())
        self._j2 = tuple(self.axis2.tolist())

    def with_angle(self, angle: float) -> TwoAxisJoint:
        """This joint with the angle between ``axis1`` and ``j2'`` set to ``angle`` (rad).

        The axes stay; the zero pose turns about ``n = j2' × j1`` (the joint frame's y axis),
        ``q_ref' = R(n, θ − angle) ⊗ q_ref``, so that ``j2'`` turns in the plane of the two
        axes: α and β of a given ``q_S1_S2`` stay, the residual γ changes by the difference.
        """
        n = np.cross(self.axis2_zero, self.axis1)
        turn = quat.from_axis_angle(n / np.linalg.norm(n), math.acos(self.c0) - angle)
        q_ref = quat.IDENTITY if self.reference_quat_rel is None else self.reference_quat_rel
        return TwoAxisJoint(self.axis1, self.axis2, quat.multiply(turn, q_ref))

    # --- measurement and window statistics (vectorised) ----------------------------------------

    def measurements(
        self, q_E1_S1: FloatArray, q_E2_S2: FloatArray
    ) -> tuple[ComplexArray, FloatArray]:
        """Per-sample ``w = b_h conj(a_h)`` ``(N,)`` complex and ``d = a_z b_z − c0`` ``(N,)``.

        Samples whose orientations are not finite measure nothing (``w = d = 0``).
        """
        return self.measurements_of_pairs(*self.axis_pairs(q_E1_S1, q_E2_S2))

    def axis_pairs(
        self, q_E1_S1: FloatArray, q_E2_S2: FloatArray
    ) -> tuple[ComplexArray, ComplexArray]:
        """Both orientations ``(N, 4)`` in frames whose z axis is the joint axis, as complex
        pairs ``(2, N)`` (:meth:`magfree.stages.hinge.Hinge.axis_pairs`): the input of
        :meth:`measurements_of_pairs` and :meth:`relative_orientation_of_pairs`."""
        return constraint.axis_pairs(q_E1_S1, self._F1), constraint.axis_pairs(q_E2_S2, self._F2)

    def measurements_of_pairs(
        self, C1: ComplexArray, C2: ComplexArray
    ) -> tuple[ComplexArray, FloatArray]:
        """:meth:`measurements` from :meth:`axis_pairs`.

        With ``q = A + B i`` the joint axis (e_z of the axis frame) in E has the horizontal
        part ``−2i A B`` and the vertical ``|A|² − |B|²``
        (:func:`magfree.stages.constraint.heading_measurement_pairs`), so
        ``w = 4 (A2 B2) conj(A1 B1)`` — the hinge's ``z`` conjugated.
        """
        A1, B1 = C1
        A2, B2 = C2
        w = np.conj(A1 * B1)
        w *= A2 * B2
        w *= 4.0
        d = (A1.real**2 + A1.imag**2 - B1.real**2 - B1.imag**2) * (
            A2.real**2 + A2.imag**2 - B2.real**2 - B2.imag**2
        )
        d -= self.c0
        if not np.isfinite(w.sum() + d.sum()):
            bad = ~(np.isfinite(w) & np.isfinite(d))
            w = np.where(bad, 0.0, w)
            d = np.where(bad, 0.0, d)
        return w, d

    @staticmethod
    def window_sums(
        w: ComplexArray,
        d: FloatArray,
        block: int,
        rest_information: float = 1.0,
        rest: BoolArray | None = None,
    ) -> WindowSums:
        """:class:`WindowSums` of the complete windows of ``block`` samples of ``w``, ``d (N,)``.

        The weight ``ω`` is ``rest_information`` for samples where both sensors rest
        (``rest``), 1 otherwise; a trailing partial window is left out.
        """
        m = len(w) // block
        w = w[: m * block]
        d = d[: m * block]

        def rows(x: NDArray) -> NDArray:
            return _row_sums(x.reshape(m, block))  # the hinge's window sums (heading.py)

        if rest is None or not rest[: m * block].any():  # all weights 1
            return WindowSums(rows(w.real**2 + w.imag**2), rows(w * w), rows(d * w), rows(d * d))
        om = np.where(rest[: m * block], rest_information, 1.0)
        ow = om * w
        return WindowSums(
            rows(om * (w.real**2 + w.imag**2)), rows(ow * w), rows(ow * d), rows(om * d * d)
        )

    def angle_sums(
        self,
        w: ComplexArray,
        d: FloatArray,
        block: int,
        rest_information: float = 1.0,
        rest: BoolArray | None = None,
    ) -> AngleSums:
        """:class:`AngleSums` of the complete windows of :meth:`measurements` ``w``, ``d``
        ``(N,)`` (weights as :meth:`window_sums`; samples that measure nothing, ``w = 0``,
        count in no sum)."""
        return self.angle_sums_of(w, d + self.c0, block, rest_information, rest)

    @staticmethod
    def angle_sums_of(
        w: ComplexArray,
        p: FloatArray,
        block: int,
        rest_information: float = 1.0,
        rest: BoolArray | None = None,
    ) -> AngleSums:
        """:meth:`angle_sums` of ``w`` and ``p = a_z b_z`` ``(N,)`` (``d + c0``)."""
        m = len(w) // block
        w = w[: m * block]
        valid = (w != 0).astype(np.float64)
        p = p[: m * block] * valid
        om = valid
        if rest is not None and rest[: m * block].any():
            om = valid * np.where(rest[: m * block], rest_information, 1.0)
        ow = om * w
        op = om * p

        def rows(x: NDArray) -> NDArray:
            return _row_sums(x.reshape(m, block))

        return AngleSums(
            rows(om * (w.real**2 + w.imag**2)),
            rows(ow * w),
            rows(ow * p),
            rows(ow),
            rows(op * p),
            rows(op),
            rows(om),
        )

    @staticmethod
    def cost(sums: WindowSums, delta: ArrayLike) -> FloatArray:
        """``J(δ)`` of each window at ``delta`` (broadcast against the windows)."""
        e = np.exp(1j * np.asarray(delta, dtype=np.float64))
        return 0.5 * sums.S1 + 0.5 * (e * e * sums.S2).real + 2.0 * (e * sums.T).real + sums.U

    @staticmethod
    def gradient_curvature(sums: WindowSums, delta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``½ J'(δ) = Σ ω r ∂r/∂δ`` and the Gauss-Newton curvature ``Σ ω (∂r/∂δ)²``."""
        e = np.exp(1j * np.asarray(delta, dtype=np.float64))
        e2s = e * e * sums.S2
        return -0.5 * e2s.imag - (e * sums.T).imag, 0.5 * (sums.S1 - e2s.real)

    # --- outputs (vectorised) ------------------------------------------------------------------

    @staticmethod
    def relative_orientation(
        q_E1_S1: FloatArray, q_E2_S2: FloatArray, delta: FloatArray
    ) -> FloatArray:
        """Eq. (1): ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2`` ``(N, 4)`` (the hinge's)."""
        return joint.relative_orientation(q_E1_S1, q_E2_S2, delta)

    def relative_orientation_of_pairs(
        self, C1: ComplexArray, C2: ComplexArray, e: ComplexArray
    ) -> FloatArray:
        """Eq. (1) ``(N, 4)`` from :meth:`axis_pairs` and ``e = exp(i δ/2)`` ``(N,)``
        (:func:`magfree.stages.joint.hinge_outputs`, whose hinge angles are not used)."""
        return joint.hinge_outputs(C1, C2, e, self._K)[0]

    def outputs_of_pairs(
        self, C1: ComplexArray, C2: ComplexArray, e: ComplexArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Eq. (1), the angles, the residual and the middle frame from :meth:`axis_pairs` and
        ``e = exp(i δ/2)`` ``(N,)`` in one pass of blocks: :meth:`relative_orientation_of_pairs`,
        :meth:`angles_and_residual` and :meth:`quat_middle` at once.

        The decomposition's quaternion ``q_G ⊗ R_y(φ) = M q_S1_S2`` is ``(M K)(P, Q)`` of the
        same pairs as ``q_S1_S2 = K (P, Q)`` (:func:`magfree.stages.joint.hinge_outputs`); the
        angles do not depend on the sign of ``q_S1_S2``.

        Returns
        -------
        q_S1_S2 : (N, 4) array
        angles : (N, 2) array
            (α, β), rad.
        residual : (N,) array
            γ, rad.
        quat_middle : (N, 4) array
        """
        n = len(e)
        q_rel = np.empty((n, 4))
        qg = np.empty((n, 4))
        angles = np.empty((n, 2))
        res = np.empty(n)
        KP, KQ = joint._split(self._K)
        GP, GQ = joint._split(self.angle_map @ self._K)
        for sl in _blocks.slices(n):
            P, Q = joint._eq1_pairs(C1[0, sl], C1[1, sl], C2[0, sl], C2[1, sl], e[sl])
            joint._to_quat(P, Q, KP, KQ, q_rel[sl])
            joint._to_quat(P, Q, GP, GQ, qg[sl])
            w, x, y, z = qg[sl].T
            angles[sl, 0] = np.arctan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))
            res[sl] = np.arcsin(np.clip(2.0 * (x * z + w * y), -1.0, 1.0))
            angles[sl, 1] = np.arctan2(2.0 * (w * z - x * y), 1.0 - 2.0 * (y * y + z * z))
        res -= self.phi
        middle = qg  # reused: the middle frame R(axis1, α)
        half = 0.5 * angles[:, 0]
        np.cos(half, out=middle[:, 0])
        np.multiply.outer(np.sin(half), self.axis1, out=middle[:, 1:])
        return q_rel, angles, res, middle

    def angles_and_residual(self, q_S1_S2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint angles ``(N, 2)`` (α about ``axis1``, β about ``axis2``) and residual γ ``(N,)``.

        rad; α, β in (-π, π], counted from the zero pose; γ (signed) the rotation about
        ``n`` that the model does not have (module docstring). NaN rows stay NaN.
        """
        n = len(q_S1_S2)
        angles = np.empty((n, 2))
        res = np.empty(n)
        for sl in _blocks.slices(n):
            w, x, y, z = self.angle_map @ np.asarray(q_S1_S2[sl]).T
            angles[sl, 0] = np.arctan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))
            res[sl] = np.arcsin(np.clip(2.0 * (x * z + w * y), -1.0, 1.0)) - self.phi
            angles[sl, 1] = np.arctan2(2.0 * (w * z - x * y), 1.0 - 2.0 * (y * y + z * z))
        return angles, res

    def model_quat(self, angles: FloatArray) -> FloatArray:
        """``R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)`` ``(N, 4)`` of angles ``(N, 2)`` (rad).

        Of :meth:`angles_and_residual`'s angles: ``q_S1_S2`` projected onto the model (the
        residual γ removed), the 2-DoF twin of
        :func:`magfree.stages.joint.project_onto_hinge`. NaN rows stay NaN.
        """
        angles = np.asarray(angles, dtype=np.float64)
        q = quat.from_axis_angle(self.axis1, angles[:, 0])
        if self.reference_quat_rel is not None:
            q = quat.multiply(q, self.reference_quat_rel)
        return quat.multiply(q, quat.from_axis_angle(self.axis2, angles[:, 1]))

    vertical_reason = "both axes near vertical"  # why δ is unobservable, in the warnings
    axes_name = "joint axes"

    def track_outputs(
        self, q_S1_S2: FloatArray, reference_quat_rel: FloatArray | None = None
    ) -> dict[str, FloatArray | int]:
        """The joint's fields of a tracking result from ``q_S1_S2`` ``(N, 4)``.

        ``joint_angle`` (α), ``joint_angles`` ``(N, 2)``, ``residual`` (γ) and ``quat_middle``
        ``(N, 4)``, with ``dof`` = 2; the zero pose is the joint's own
        (``reference_quat_rel`` is not used: it is part of the model, given at construction).
        """
        angles, res = self.angles_and_residual(q_S1_S2)
        return {
            "joint_angle": angles[:, 0],
            "joint_angles": angles,
            "residual": res,
            "quat_middle": self.quat_middle(angles[:, 0]),
            "dof": 2,
        }

    def quat_middle(self, alpha: FloatArray) -> FloatArray:
        """``R(axis1, α)`` ``(N, 4)``: the frame that turns with the first axis only, in S1.

        The middle segment of a hinge–hinge chain (``q_S1_mid``); S1 itself at α = 0.
        """
        return quat.from_axis_angle(self.axis1, np.asarray(alpha, dtype=np.float64))

    # --- one sample in plain floats (the streaming tracker; tested against the above) --------

    def measurement_1(self, q1: Quat1, q2: Quat1) -> tuple[float, float, float]:
        """:meth:`measurements` of one sample: ``(Re w, Im w, d)``; ``q1``, ``q2`` as 4 floats."""
        ax, ay, az = quat.rotate_1(*q1, *self._j1)
        bx, by, bz = quat.rotate_1(*q2, *self._j2)
        return bx * ax + by * ay, by * ax - bx * ay, az * bz - self.c0

    @staticmethod
    def gradient_curvature_1(
        S1: float, S2: complex, T: complex, delta: float
    ) -> tuple[float, float]:
        """:meth:`gradient_curvature` of one window's sums at ``delta``, plain floats."""
        c, s = math.cos(delta), math.sin(delta)
        e2r, e2i = c * c - s * s, 2.0 * c * s
        e2s_re = e2r * S2.real - e2i * S2.imag
        e2s_im = e2r * S2.imag + e2i * S2.real
        return -0.5 * e2s_im - (c * T.imag + s * T.real), 0.5 * (S1 - e2s_re)

    relative_orientation_1 = staticmethod(joint.relative_orientation_1)

    def angles_and_residual_1(self, q_S1_S2: Quat1) -> tuple[float, float, float]:
        """:meth:`angles_and_residual` of one ``q_S1_S2``: ``(α, β, γ)``, rad."""
        qw, qx, qy, qz = q_S1_S2
        w, x, y, z = (r[0] * qw + r[1] * qx + r[2] * qy + r[3] * qz for r in self._M)
        alpha = math.atan2(2.0 * (w * x - y * z), 1.0 - 2.0 * (x * x + y * y))
        gamma = math.asin(min(1.0, max(-1.0, 2.0 * (x * z + w * y)))) - self.phi
        beta = math.atan2(2.0 * (w * z - x * y), 1.0 - 2.0 * (y * y + z * z))
        return alpha, beta, gamma
