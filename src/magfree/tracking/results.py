"""The result types of tracking: one record of per-sample outputs for every path.

:class:`JointOutputs` defines the outputs that offline tracking, causal tracking and the chunks
of :class:`magfree.HingeTracker` share (relative orientation, joint angle, δ, rating, residual,
the two orientations used); :class:`TrackResult` (a whole recording, :func:`magfree.track`) and
:class:`StreamChunk` (one :meth:`magfree.HingeTracker.update_batch` call) add what only they
have. All are constructed by keyword.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..stages import joint
from ..stages.axes import HingeAxes
from ..stages.axes_refine import AxesRefinement
from ..stages.heading import HeadingParams, rating_from_variance
from ..stages.two_axis import TwoAxisJoint
from ..stages.two_axis_angle import AxesAngle

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class JointOutputs:
    """The per-sample outputs of every tracking path, ``n`` samples, sample-major float64.

    Attributes
    ----------
    quat_rel : (n, 4) array
        ``q_S1_S2``: orientation of segment 2 relative to segment 1 (eq. 1); NaN where there is
        no estimate (dropouts, axes not known yet).
    joint_angle : (n,) array
        Rotation of segment 2 relative to segment 1 about the hinge axis, rad in (-π, π],
        positive counter-clockwise about ``axis1`` (right-hand rule). Its zero: see
        ``reference_quat_rel`` and :func:`magfree.track` ("The joint angle's zero").
    heading_offset : (n,) array
        δ(t), rad in (-π, π]: ``q_E1_E2 = R_z(δ)``.
    rating : (n,) array
        Certainty 0..1 of δ at each sample (NaN for the baselines, which estimate no δ).
    residual : (n,) array
        Constraint residual: angle between ``q_S1_S2 · axis2`` and ``axis1``, rad; 0 for a
        perfect hinge.
    quat1, quat2 : (n, 4) arrays
        The orientations used: ``q_E1_S1``, ``q_E2_S2`` (6D; 9D for ``method="9d"``; online 6D
        in a chunk; NaN at dropouts).
    mount : str
        The declared mounting (``Settings.mount``): ``"rigid"`` (default) or ``"soft"``; it
        chooses :attr:`quat_rel_segments`.
    """

    quat_rel: FloatArray
    joint_angle: FloatArray
    heading_offset: FloatArray
    rating: FloatArray
    residual: FloatArray
    quat1: FloatArray
    quat2: FloatArray
    mount: str = "rigid"

    @property
    def quat_rel_segments(self) -> FloatArray:
        """The segments' relative orientation ``q_S1_S2`` ``(n, 4)`` under the declared mount.

        ``mount="rigid"``: :attr:`quat_rel` (eq. 1), nothing removed — a sensor fixed rigidly to
        its segment turns with it, and whatever the sensors do beyond the joint model (a
        joint's play, axes that are off) is the segments' motion too. ``mount="soft"``:
        ``quat_rel_joint``, ``quat_rel`` projected onto the joint model (the rotation about the
        hinge by the joint angle; for ``dof=2`` ``R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)``): the sensors'
        motion beyond it (soft-tissue wobble, mounting offset) removed. The joint angles are the
        same under either. NaN where ``quat_rel`` is.
        """
        return self.quat_rel if self.mount == "rigid" else self.quat_rel_joint  # type: ignore[attr-defined]


@dataclass(frozen=True, kw_only=True)
class StreamChunk(JointOutputs):
    """Outputs of one :meth:`magfree.HingeTracker.update_batch` call, ``n`` samples.

    The fields of :class:`JointOutputs` (``quat_rel`` ... ``quat2``), and:

    Attributes
    ----------
    heading_variance : (n,) array
        Variance of δ, rad² (its square root is :attr:`heading_std`, as in
        :class:`magfree.TrackResult`; :meth:`magfree.TrackResult.from_chunk` makes one of it).
    observability : (n,) array
        Product of the horizontal projections of the two joint axes, 0..1.
    rest : (n,) bool array
        Both sensors at rest (VQF's rest detection).
    joint_angles, quat_middle : (n, 2), (n, 4) arrays or None
        A two-axis joint's (α, β) and middle frame (``HingeTracker(..., dof=2)``, as
        :class:`TrackResult`); None for a hinge.
    quat_rel_joint : (n, 4) array or None
        ``mount="soft"``: ``quat_rel`` projected onto the joint model, per sample with the axes
        in use at that sample (what :attr:`quat_rel_segments` gives); None for
        ``mount="rigid"`` (not computed: :attr:`quat_rel_segments` is ``quat_rel``).
    """

    heading_variance: FloatArray
    observability: FloatArray
    rest: NDArray[np.bool_]
    joint_angles: FloatArray | None = None
    quat_middle: FloatArray | None = None
    quat_rel_joint: FloatArray | None = None

    @property
    def heading_std(self) -> FloatArray:
        """Standard deviation of δ, rad, ``(n,)``: ``sqrt(heading_variance)``."""
        return np.sqrt(self.heading_variance)

    @classmethod
    def from_steps(
        cls,
        x: FloatArray,
        P: FloatArray,
        counts: NDArray[np.intp],
        params: HeadingParams,
        **outputs: object,
    ) -> StreamChunk:
        """A chunk whose δ is held in steps, as the causal heading filters give it: δ
        (unwrapped, rad) and its variance ``(s,)``, each for ``counts[i]`` samples, and the
        per-sample ``outputs`` (the other fields, by name)."""
        return cls(
            heading_offset=np.repeat(np.arctan2(np.sin(x), np.cos(x)), counts),
            rating=np.repeat(rating_from_variance(P, params), counts),
            heading_variance=np.repeat(P, counts),
            **outputs,
        )


@dataclass(frozen=True, kw_only=True)
class TrackResult(JointOutputs):
    """Result of :func:`magfree.track`, ``N`` samples.

    The fields of :class:`JointOutputs` (``quat_rel`` ... ``quat2``; ``quat1``, ``quat2`` are 6D,
    9D for ``method="9d"``), and:

    Attributes
    ----------
    heading_std : (N,) array
        Standard deviation of δ, rad (NaN for the baselines); its square is
        :attr:`heading_variance`, as in :class:`magfree.StreamChunk`.
    axis1, axis2 : (3,) arrays
        Unit hinge axis in S1 and in S2: the axes used (estimated, given, or the given ones
        refined from the motion, ``axes_refinement``).
    rate : float
        Sampling rate, Hz.
    method : str
        ``"kc"``, ``"6d"`` or ``"9d"``.
    causal : bool
        Whether only past samples were used at each sample.
    axes : HingeAxes or None
        The hinge axes used and how far to trust them. Estimated (``track`` called without
        axes): the estimate with its certainty (``axis1``/``axis2`` above are then
        ``axes.axis1``/``axes.axis2``; causally, the last online estimate). Given: an echo of
        them, ``axes.method == "given"``, certainty 1.
    reference_quat_rel : (4,) array or None
        The pose ``q_S1_S2`` at which the joint angle is 0, when one was given; when the given
        hinge axes were refined (:attr:`axes_refinement`), without a pose given, the pose in
        which the given axes' hinge frames coincide (the zero the given axes define, kept).
    warnings : tuple of str
        What the tracker found and did that the user should know (dropouts bridged or not,
        saturation, phases where δ was not observable); each was also issued as a
        :class:`magfree.inputs.quality.MagfreeWarning`.
    dof : int
        1 for a hinge, 2 for a two-axis joint (``track(..., dof=2)``,
        ``docs/conventions.md``). With 2, ``axis1``/``axis2`` are the first axis (in S1) and
        the second (in S2), ``joint_angle`` is α, ``residual`` the signed residual γ (rad), and
        ``reference_quat_rel`` the zero pose of the model (α = β = 0 there).
    joint_angles : (N, 2) array or None
        ``dof=2``: (α about ``axis1``, β about ``axis2``), rad in (-π, π], with
        ``q_S1_S2 = R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)``; None for a hinge (``joint_angle``).
    quat_middle : (N, 4) array or None
        ``dof=2``: ``R(axis1, α)``, the orientation of the frame that turns with the first axis
        only, relative to S1 (the sensorless middle segment of a hinge–hinge chain); None for
        a hinge.
    axes_angle : AxesAngle or None
        ``dof=2``: the angle between the two axes the constraint used (``angle_deg``), the
        given one (``given_deg``), the estimate from the motion with its standard deviation
        (``estimate_deg``, ``std_deg``; offline only) and whether it was used (``estimated``,
        ``method``; ``reason`` says why not). None for a hinge.
    quat_rel_joint_causal : (N, 4) array or None
        Causal results with ``mount="soft"``: the tracker's per-sample projection onto the
        joint model (:attr:`StreamChunk.quat_rel_joint`, with the axes in use at each sample),
        which :attr:`quat_rel_joint` returns; None otherwise.
    axes_refinement : AxesRefinement or None
        A hinge with given axes (``method="kc"``): the given axes (``given1``, ``given2``),
        their refinement from the motion (``estimate1``, ``estimate2``, ``moved_deg`` and
        ``std_deg`` per axis), whether it was used (``refined``, ``method``; ``reason`` says
        why not). ``axis1``/``axis2`` above are the axes used; the joint angle's zero stays
        the given axes' (:mod:`magfree.stages.axes_refine`). ``dof=2`` offline: the two axes
        of the joint refined with the angle between them (``dof == 2``,
        :mod:`magfree.stages.two_axis_refine`; :attr:`axes_angle` then holds the refined
        angle). None with estimated axes, for ``dof=2`` causal and the baselines.
    """

    heading_std: FloatArray
    axis1: FloatArray
    axis2: FloatArray
    rate: float
    method: str
    causal: bool
    warnings: tuple[str, ...] = ()
    axes: HingeAxes | None = None
    reference_quat_rel: FloatArray | None = None
    dof: int = 1
    joint_angles: FloatArray | None = None
    quat_middle: FloatArray | None = None
    axes_angle: AxesAngle | None = None
    quat_rel_joint_causal: FloatArray | None = None
    axes_refinement: AxesRefinement | None = None

    @classmethod
    def from_chunk(
        cls,
        chunk: StreamChunk,
        axis1: ArrayLike,
        axis2: ArrayLike,
        rate: float,
        *,
        warnings: tuple[str, ...] = (),
        axes: HingeAxes | None = None,
        reference_quat_rel: FloatArray | None = None,
        axes_angle: AxesAngle | None = None,
        axes_refinement: AxesRefinement | None = None,
    ) -> TrackResult:
        """The result of causal tracking (``method="kc"``) from the outputs of
        :meth:`magfree.HingeTracker.update_batch`, ``chunk``, with the axes ``(3,)`` in S1 and
        S2 that the tracker used and the sampling rate ``rate`` (Hz). The arrays are shared, not
        copied.
        """
        return cls(
            **{name: getattr(chunk, name) for name in JOINT_OUTPUTS},
            heading_std=chunk.heading_std,
            axis1=np.asarray(axis1, dtype=float),
            axis2=np.asarray(axis2, dtype=float),
            rate=float(rate),
            method="kc",
            causal=True,
            warnings=tuple(warnings),
            axes=axes,
            reference_quat_rel=reference_quat_rel,
            dof=1 if chunk.joint_angles is None else 2,
            joint_angles=chunk.joint_angles,
            quat_middle=chunk.quat_middle,
            axes_angle=axes_angle,
            quat_rel_joint_causal=chunk.quat_rel_joint,
            axes_refinement=axes_refinement,
        )

    @property
    def heading_variance(self) -> FloatArray:
        """Variance of δ, rad², ``(N,)``: ``heading_std**2`` (the name of
        :class:`magfree.StreamChunk` and :class:`magfree.HingeTracker`)."""
        return self.heading_std**2

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.quat_rel)

    @property
    def t(self) -> FloatArray:
        """Time of each sample, s, from 0."""
        return np.arange(self.n) / self.rate

    @property
    def quat_rel_hinge(self) -> FloatArray:
        """``q_S1_S2`` ``(N, 4)`` projected onto the hinge about ``axis1``/``axis2``.

        :func:`magfree.stages.joint.project_onto_hinge` of ``quat_rel``: the rotation about the
        hinge by the joint angle (its ``joint_angle`` before the zero pose), the sensors' motion
        beyond the hinge removed. For sensors on soft tissue (whose segments form the hinge) it
        is the better estimate of the segments' relative orientation; for rigid mounts on a
        joint with play, or with axes that are off the real hinge, ``quat_rel`` is (README,
        "Accuracy on real recordings"). ``Settings.mount`` declares which one
        :attr:`quat_rel_segments` is.
        """
        return joint.project_onto_hinge(self.quat_rel, self.axis1, self.axis2)

    @property
    def quat_rel_joint(self) -> FloatArray:
        """``q_S1_S2`` ``(N, 4)`` projected onto the joint model: :attr:`quat_rel_hinge` for a
        hinge; for ``dof=2`` ``R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)`` of :attr:`joint_angles`
        (the residual γ removed, :meth:`magfree.stages.two_axis.TwoAxisJoint.model_quat`).
        Causal results with ``mount="soft"`` keep the tracker's, made with the axes in use at
        each sample (online axes change while tracking)."""
        if self.quat_rel_joint_causal is not None:
            return self.quat_rel_joint_causal
        if self.dof == 1 or self.joint_angles is None:
            return self.quat_rel_hinge
        model = TwoAxisJoint(self.axis1, self.axis2, self.reference_quat_rel)
        a = self.axes_angle
        if a is None or a.angle_deg == a.given_deg:
            return model.model_quat(self.joint_angles)
        out = model.with_angle(np.radians(a.angle_deg)).model_quat(self.joint_angles)
        if np.isfinite(a.since_s):  # causal: the given angle before the switch
            k = max(0, round(a.since_s * self.rate) - 1)
            out[:k] = model.model_quat(self.joint_angles[:k])
        return out


JOINT_OUTPUTS = tuple(JointOutputs.__dataclass_fields__)  # the shared fields' names
