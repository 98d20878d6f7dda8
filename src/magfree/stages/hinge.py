"""The hinge constraint of one pair of axes, built once: frames, measurement z, eq. (1), outputs.

A :class:`Hinge` is made from the joint axis in each sensor frame (``axis1`` in S1, ``axis2`` in
S2) and owns everything that depends on them alone: the hinge frames (x = joint axis,
:class:`~magfree.stages.constraint.HingeFrames`, which fix the zero of the joint angle), the
per-sample
heading measurement ``z = a_h · conj(b_h)`` (``constraint.py``), eq. (1) ``q_S1_S2 =
inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2``, the joint angle and the constraint residual (eq. 2) — in
vectorised form over samples and, for the streaming tracker, per sample in plain floats.

The kernels stay where the mathematics is written out (``constraint.py``: axis-frame complex
pairs, z, the δ-free parts of eq. 1 and the residuals β, γ; ``joint.py``: eq. 1, joint angle and
residual); this class builds their constant matrices once and is the one thing the stages hold.
Tracking, the heading filter and the streaming tracker take a ``Hinge``; a joint with two
degrees of freedom would be a sibling class with the same methods.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import quat
from . import constraint, joint

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
Quat1 = tuple[float, float, float, float]


class Hinge:
    """A hinge joint with axis ``axis1`` in S1 and ``axis2`` in S2.

    Parameters
    ----------
    axis1, axis2 : (3,) array_like
        Unit joint axis in the sensor frames S1 and S2 (not normalised here; see
        :func:`magfree.stages.constraint.unit_axis` for checked input).

    Attributes
    ----------
    axis1, axis2 : (3,) arrays
    frames : HingeFrames
        Hinge frames (x = joint axis) and the axis frames (z = joint axis) of the kernels.
    hinge_map : (4, 4) array
        ``M`` with ``q_H1_H2 = M q_S1_S2`` (:func:`magfree.stages.joint.hinge_map`).
    """

    def __init__(self, axis1: ArrayLike, axis2: ArrayLike) -> None:
        self.axis1 = np.asarray(axis1, dtype=np.float64)
        self.axis2 = np.asarray(axis2, dtype=np.float64)
        self.frames = constraint.HingeFrames.from_axes(self.axis1, self.axis2)
        self.hinge_map = self.frames.hinge_map
        self._F1, self._F2 = self.frames.pair_matrices
        self._K = joint.pair_map(self.frames)
        self._M = tuple(tuple(r) for r in self.hinge_map.tolist())
        self._j1 = tuple(self.axis1.tolist())
        self._j2 = tuple(self.axis2.tolist())

    # --- vectorised over samples ---------------------------------------------------------------

    def axis_pairs(
        self, q_E1_S1: FloatArray, q_E2_S2: FloatArray
    ) -> tuple[ComplexArray, ComplexArray]:
        """Both sensors' orientations ``(N, 4)`` in the axis frames, as complex pairs ``(2, N)``.

        :func:`magfree.stages.constraint.axis_pairs`; the input of :meth:`measurements_of_pairs` and
        :meth:`outputs`, so a caller that needs both computes them once.
        """
        return constraint.axis_pairs(q_E1_S1, self._F1), constraint.axis_pairs(q_E2_S2, self._F2)

    def measurements(self, q_E1_S1: FloatArray, q_E2_S2: FloatArray) -> ComplexArray:
        """Per-sample heading measurement ``z = a_h · conj(b_h)`` ``(N,)`` from ``(N, 4)``.

        ``arg z`` is the δ that aligns the two axes at the sample, ``|z|`` how well it observes
        δ. Not finite where an orientation is not.
        """
        return self.measurements_of_pairs(*self.axis_pairs(q_E1_S1, q_E2_S2))

    @staticmethod
    def measurements_of_pairs(C1: ComplexArray, C2: ComplexArray) -> ComplexArray:
        """:meth:`measurements` from :meth:`axis_pairs` ``(2, N)`` each."""
        return constraint.heading_measurement_pairs(C1, C2)

    def quat_parts(self, q_E1_S1: FloatArray, q_E2_S2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The δ-free parts ``A, B (N, 4)`` of ``q_H1_H2(δ) = cos(δ/2) A + sin(δ/2) B``.

        :func:`magfree.stages.constraint.hinge_quat_parts`: the residuals of eq. (2) for any δ.
        """
        return constraint.hinge_quat_parts(q_E1_S1, q_E2_S2, self.frames)

    @staticmethod
    def relative_orientation(
        q_E1_S1: FloatArray, q_E2_S2: FloatArray, delta: FloatArray
    ) -> FloatArray:
        """Eq. (1): ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2`` ``(N, 4)`` from the
        orientations ``(N, 4)`` and δ ``(N,)``, rad.

        :func:`magfree.stages.joint.relative_orientation`; :meth:`outputs` computes it with
        the joint angle from :meth:`axis_pairs`.
        """
        return joint.relative_orientation(q_E1_S1, q_E2_S2, delta)

    def outputs(
        self, C1: ComplexArray, C2: ComplexArray, e: ComplexArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Eq. (1), joint angle and residual ``(N, 4), (N,), (N,)`` from :meth:`axis_pairs`.

        ``e = exp(i δ/2)`` ``(N,)`` of the heading offset
        (:func:`magfree.stages.joint.hinge_outputs`);
        the angle has no reference pose.
        """
        return joint.hinge_outputs(C1, C2, e, self._K)

    def angle_and_residual(
        self, q_S1_S2: FloatArray, reference_quat_rel: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Joint angle (counted from ``reference_quat_rel`` when given) and residual, rad ``(N,)``.

        :func:`magfree.stages.joint.angle_and_residual` of ``q_S1_S2 (N, 4)``.
        """
        return joint.angle_and_residual(
            q_S1_S2, self.axis1, self.axis2, reference_quat_rel, self.hinge_map
        )

    vertical_reason = "hinge axis near vertical"  # why δ is unobservable, in the warnings
    axes_name = "hinge axes"

    def track_outputs(
        self, q_S1_S2: FloatArray, reference_quat_rel: FloatArray | None = None
    ) -> dict[str, FloatArray]:
        """The joint's fields of a tracking result: ``joint_angle``, ``residual`` ``(N,)``.

        :meth:`angle_and_residual`; :meth:`TwoAxisJoint.track_outputs
        <magfree.stages.two_axis.TwoAxisJoint.track_outputs>` gives its own.
        """
        alpha, res = self.angle_and_residual(q_S1_S2, reference_quat_rel)
        return {"joint_angle": alpha, "residual": res}

    def reference_angle(self, reference_quat_rel: FloatArray | None) -> float:
        """Joint angle (rad) of the pose that counts as 0; 0.0 without one."""
        if reference_quat_rel is None:
            return 0.0
        return float(self.angle_and_residual(np.asarray(reference_quat_rel)[None, :])[0][0])

    # --- one sample in plain floats (the streaming tracker; tested against the above) ----------

    def measurement_1(self, q1: Quat1, q2: Quat1) -> tuple[float, float]:
        """:meth:`measurements` of one sample: ``(Re z, Im z)``; ``q1``, ``q2`` as 4 floats."""
        ax, ay, _ = quat.rotate_1(*q1, *self._j1)
        bx, by, _ = quat.rotate_1(*q2, *self._j2)
        return ax * bx + ay * by, ay * bx - ax * by

    relative_orientation_1 = staticmethod(joint.relative_orientation_1)

    def angle_and_residual_1(self, q_S1_S2: Quat1) -> tuple[float, float]:
        """:meth:`angle_and_residual` of one ``q_S1_S2`` (no reference pose), rad."""
        return joint.angle_and_residual_1(q_S1_S2, self._M)
