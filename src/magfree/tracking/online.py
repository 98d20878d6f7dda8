"""``HingeTracker``: the causal flow sample by sample, for live sensors.

One state machine serves both entry points: :meth:`HingeTracker.update` runs it for one sample
in plain Python, :meth:`HingeTracker.update_batch` runs it for a chunk with the loop
vectorised, and :func:`magfree.track` with ``causal=True`` is ``update_batch`` on the whole
recording. The output at sample k depends only on samples up to k; memory is bounded by one
heading window, whatever the length of the stream (a two-axis joint whose angle between the
axes is being estimated keeps 128 bytes per second of motion until it is taken over, at
most an hour's, under 1 MB; an online axis estimate keeps its bounded store).

Samples with a NaN or infinite value (dropouts) are accepted: the orientation filters skip
them, the heading filter counts them as windows without information, and the outputs of that
sample are NaN (``heading_offset`` and ``rating`` stay defined: δ is held).

What a hinge and a two-axis joint each do after the orientations (measurement, heading filter,
outputs; per sample and per chunk) is in ``online_hinge`` and ``online_two_axis``. Beside it:
``online_inputs`` (the input rule on a sample or chunk), ``online_axes`` (the online axis
estimate and when to take it over) with ``online_provisional`` (axes in use before they have
converged), ``online_refine`` (given hinge axes checked against the motion; a two-axis
joint's in ``online_two_axis_refine``), ``online_notes``
(what the tracker says while it runs), ``online_chunks`` (a chunk's record), ``continuity``
(one quaternion sign across samples and calls), ``results`` (:class:`StreamChunk`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..inputs import dropouts, validate
from ..inputs.stream_watch import StreamWatch
from ..settings import Settings
from ..stages import fusion
from ..stages.axes import HingeAxes, HingeAxisEstimator
from ..stages.axes_refine import AxesRefinement
from ..stages.heading import INITIAL_VARIANCE, CausalHeading, rating_from_variance
from ..stages.heading_two_axis import CausalTwoAxisHeading, HeadingStart
from ..stages.hinge import Hinge
from ..stages.two_axis import TwoAxisJoint
from ..stages.two_axis_angle import AxesAngle
from ..stages.two_axis_angle_online import CausalAngle
from . import (
    mounting,
    online_chunks,
    online_hinge,
    online_inputs,
    online_notes,
    online_provisional,
    online_refine,
    online_two_axis,
)
from .continuity import SignContinuity
from .fit_watch import FitWatch
from .online_axes import OnlineAxes
from .online_two_axis_refine import DeltaLog
from .results import StreamChunk

FloatArray = NDArray[np.float64]

_NAN4 = np.full(4, np.nan)
_NAN3 = np.full(3, np.nan)
# below this many samples update_batch loops over update: the vectorised flow's set-up costs
# more than the loop (benchmarks/tuning.py)
_FEW_SAMPLES = 16


class HingeTracker:
    """Real-time magnetometer-free hinge tracking, one sample (or chunk) at a time.

    Parameters
    ----------
    rate : float
        Sampling rate, Hz.
    axis1, axis2 : (3,) array-like or None
        Hinge axis in S1 and in S2 (normalised here; signs must agree). Both None: the axes
        are estimated online from the motion (:class:`magfree.stages.axes.HingeAxisEstimator`),
        re-estimated every ``Settings.axis_refresh`` seconds (less often once converged, see
        ``Settings.axis_refresh_max``); outputs are NaN until the
        estimate has converged (:attr:`axes_converged`). Given axes of a hinge are refined
        online by default (``Settings.axes_refine``, :attr:`axes_refinement`).
    settings : Settings, optional
        Estimator parameters; defaults when omitted.
    reference_quat_rel : (4,) array-like, optional
        ``q_S1_S2`` that defines joint angle 0. Without it, 0 is where the hinge frames
        coincide (with ``axis1 == axis2``: where ``q_S1_S2`` is the identity); see
        :func:`magfree.track` and ``docs/conventions.md``. With ``dof=2``: the zero pose of
        the model (α = β = 0).
    dof : int
        1 (default): a hinge. 2: a two-axis joint ``R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)`` (the
        same state machine, :mod:`magfree.tracking.online_two_axis`); its axes must be given,
        and the output is NaN until the global search for δ has decided
        (:attr:`heading_start`). :attr:`joint_angles` ``(2,)`` and :attr:`quat_middle`
        ``(4,)`` (None for a hinge) and ``last_chunk`` hold them as :class:`TrackResult`
        does.

    Attributes
    ----------
    quat_rel : (4,) array
        ``q_S1_S2`` of the latest sample (eq. 1).
    quat_rel_joint : (4,) array or None
        ``Settings.mount == "soft"``: :attr:`quat_rel` projected onto the joint model with the
        axes in use at that sample (:mod:`magfree.tracking.mounting`); None for ``"rigid"``.
        :attr:`quat_rel_segments` is the declared one.
    axes_angle : AxesAngle or None
        ``dof=2``: the angle between the two axes in use (given, ``Settings.axes_angle_deg``,
        or estimated from the data so far: :mod:`magfree.stages.two_axis_angle_online`,
        taken over once, from ``axes_angle.since_s`` on); None for a hinge.
    joint_angle, heading_offset, rating, residual : float
        Of the latest sample: rad, rad (δ), 0..1, rad.
    heading_variance, observability : float
        Of the latest sample: variance of δ (rad²; :attr:`heading_std` is its square root), and
        the product of the horizontal projections of the two joint axes (0..1; NaN while the
        axes are unknown).
    quat1, quat2 : (4,) arrays
        Online 6D orientations ``q_E1_S1``, ``q_E2_S2`` of the latest sample.
    rest : bool
        Both sensors at rest at the latest sample.
    axis1, axis2 : (3,) arrays
        The axes in use (NaN while they are being estimated and have not converged).
    axes : HingeAxes or None
        The latest online axis estimate (None with given axes).
    axes_refinement : AxesRefinement or None
        A hinge with given axes: the refinement in use (``refined``), or the latest check and
        why the given axes are still in use (``reason``); None with estimated axes. With
        ``Settings.axes_refine`` checked online at doubling intervals (up to about 17 min),
        a refinement accepted tracked with from the next sample, the joint angle's zero kept
        (:mod:`magfree.tracking.online_refine`; ``dof=2``:
        :mod:`magfree.tracking.online_two_axis_refine`, ``dof == 2`` in the record).
    last_chunk : StreamChunk
        Every per-sample output (joint angle, δ, rating, ...) of the latest
        :meth:`update_batch` call.
    n : int
        Samples processed so far.
    screen : magfree.inputs.stream_watch.StreamWatch
        The input rule: samples beyond any real IMU's full scale are dropouts, and so are the
        repeats of a frozen run once it has lasted 0.25 s; the units (deg/s, g, mg) are judged
        once on the first 10 s and a contradiction is warned about (``MagfreeWarning``); a
        dead sensor or the same data in both sensors (first 10 s), an accelerometer turned
        against its gyroscope and, with given axes, files out of sync or axes whose signs do
        not pair (first 30 s, :mod:`magfree.inputs.pairing`) raise ``ValueError``. Replace it
        to judge otherwise (e.g. ``StreamWatch(rate, strict=True, flags=True)`` to stop
        instead).

    Examples
    --------
    >>> tr = HingeTracker(100.0, axis1=(1, 0, 0), axis2=(1, 0, 0))
    >>> q = tr.update(gyr1, acc1, gyr2, acc2)  # doctest: +SKIP
    """

    def __init__(
        self,
        rate: float,
        axis1: ArrayLike | None = None,
        axis2: ArrayLike | None = None,
        settings: Settings | None = None,
        *,
        reference_quat_rel: ArrayLike | None = None,
        dof: int = 1,
    ) -> None:
        self.rate = validate.rate(rate)
        self.settings = settings or Settings()
        if (axis1 is None) != (axis2 is None):
            raise ValueError("axis1/axis2: give both axes, or neither to estimate them")
        if dof not in (1, 2) or isinstance(dof, bool):
            raise ValueError(f"dof: must be 1 (hinge) or 2 (two-axis joint), got {dof!r}")
        if dof == 2 and axis1 is None:
            raise ValueError(
                "axis1/axis2: dof=2 needs both axes (the axes of a two-axis joint are not "
                "estimated from the motion)"
            )
        self.dof = dof
        self._two: TwoAxisJoint | None = None
        self._axes_angle: AxesAngle | None = None  # the angle when it is not estimated
        # a two-axis joint's (α, β) and middle frame of the latest sample, kept as numbers
        # (arrays on reading: joint_angles, quat_middle); None for a hinge
        self._angles: tuple[float, ...] | FloatArray | None = None if dof == 1 else (math.nan,) * 2
        self._middle: tuple[float, ...] | FloatArray | None = None if dof == 1 else (math.nan,) * 4
        self.reference_quat_rel = (
            None
            if reference_quat_rel is None
            else validate.quaternion(reference_quat_rel, "reference_quat_rel")
        )
        self._fusion1 = fusion.OnlineFusion(self.rate, self.settings.fusion)
        self._fusion2 = fusion.OnlineFusion(self.rate, self.settings.fusion)
        self._heading_params = self.settings.heading_params(self.rate)
        self._heading: CausalHeading | CausalTwoAxisHeading | None = None
        self._gaps1 = dropouts.CausalGaps(self.rate, self.settings.max_bridge_gap)
        self._gaps2 = dropouts.CausalGaps(self.rate, self.settings.max_bridge_gap)
        # units and dead sensors judged on the first 10 s, the frame test and (given hinge
        # axes) the lag on the first 30 s; beyond full scale and frozen runs: dropouts
        given = None
        if axis1 is not None and dof == 1:
            given = (validate.unit_axis(axis1, "axis1"), validate.unit_axis(axis2, "axis2"))
        self.screen = StreamWatch(self.rate, check=self.settings.check_units, axes=given)
        self._sign = SignContinuity()  # q_rel continues the sign of the last output
        self.n = 0
        self.axes: HingeAxes | None = None
        self.axis1 = self.axis2 = np.full(3, np.nan)
        self._online: OnlineAxes | None = None  # the online axis estimate and its schedule
        # provisional axes in use since (s), the variance of δ they add (rad²; online_provisional)
        self.axes_provisional_since: float | None = None
        self.axes_converged_at: float | None = None  # time (s) of the first converged estimate
        self._axes_var = 0.0
        self._estimator: HingeAxisEstimator | None = None
        self.axes_refinement: AxesRefinement | None = None  # given axes: their refinement
        self._zero = self.reference_quat_rel  # the pose of joint angle 0 (None: hinge frames')
        # what the tracker says while it runs, once each (also as MagfreeWarning when
        # warn_notes): the given axes do not fit, the angle taken over, ... (online_notes)
        self.notes: list[str] = []
        self.warn_notes = True
        self._fit: FitWatch | None = None
        self._angle_open: CausalAngle | None = None  # an angle estimate yet to decide
        self._deltas: DeltaLog | None = None  # dof=2, given axes checked: δ at stored samples
        if axis1 is None:  # estimated online, provisional until converged (online_provisional)
            online_provisional.start(self)
        else:
            self._use_axes(validate.unit_axis(axis1, "axis1"), validate.unit_axis(axis2, "axis2"))
            online_refine.start_given(self, dof)  # their record and online checks
            self._fit = online_notes.fit_watch(self.rate, self.settings, dof)
        self.quat_rel: FloatArray = _NAN4.copy()
        self.quat1: FloatArray = _NAN4.copy()
        self.quat2: FloatArray = _NAN4.copy()
        self.joint_angle = math.nan
        self.heading_offset = 0.0 if self._heading else math.nan
        self.heading_variance = INITIAL_VARIANCE
        self.rating = 0.0 if self._heading else math.nan
        self.residual = math.nan
        self.observability = math.nan
        self.rest = False
        # mount="soft": the latest sample projected onto the joint model (None: "rigid")
        self.quat_rel_joint: FloatArray | None = (
            None if self.settings.mount == "rigid" else _NAN4.copy()
        )

    @property
    def heading_std(self) -> float:
        """Standard deviation of δ at the latest sample, rad: ``sqrt(heading_variance)``."""
        return math.sqrt(self.heading_variance)

    @property
    def quat_rel_segments(self) -> FloatArray:
        """The segments' relative orientation of the latest sample ``(4,)`` under the declared
        mounting (``Settings.mount``): :attr:`quat_rel` for ``"rigid"``, its projection onto
        the joint model for ``"soft"`` (as :attr:`magfree.StreamChunk.quat_rel_segments`)."""
        return self.quat_rel if self.quat_rel_joint is None else self.quat_rel_joint

    @property
    def zero_quat_rel(self) -> FloatArray | None:
        """The pose ``q_S1_S2`` ``(4,)`` at which the joint angle is 0: ``reference_quat_rel``,
        or, once refined axes are in use, the pose in which the given axes' hinge frames
        coincide; None: where the hinge frames of the axes in use coincide."""
        return self._zero

    @property
    def axes_converged(self) -> bool:
        """Whether axes are in use: given, or estimated and converged (not provisional)."""
        return self._heading is not None and self.axes_provisional_since is None

    @property
    def axes_provisional(self) -> bool:
        """Whether the axes in use are a provisional estimate (not converged yet): the output
        is there, its rating includes the heading uncertainty the axes cause
        (``AxisSettings.provisional_std_deg``)."""
        return self.axes_provisional_since is not None

    def axes_status(self) -> str:
        """One line: where the online axis estimate stands (why it has not converged); with
        given axes, whether they have been refined (or why not)."""
        if self.axes_refinement is not None:
            return self.axes_refinement.summary()
        if self._online is None:
            return "axes given"
        return self._online.status(
            self.n, self.axes_converged, self.axes, self.axes_provisional_since
        )

    @property
    def joint_angles(self) -> FloatArray | None:
        """``dof=2``: (α, β) of the latest sample, rad ``(2,)``; None for a hinge."""
        return None if self._angles is None else np.array(self._angles, dtype=np.float64)

    @property
    def quat_middle(self) -> FloatArray | None:
        """``dof=2``: ``R(axis1, α)`` of the latest sample ``(4,)``; None for a hinge."""
        return None if self._middle is None else np.array(self._middle, dtype=np.float64)

    @property
    def axes_angle(self) -> AxesAngle | None:
        """``dof=2``: the angle between the two axes so far (None for a hinge): given, or
        estimated from the data so far and taken over (``since_s``: from when)."""
        h = self._heading
        if isinstance(h, CausalTwoAxisHeading) and h.angle is not None:
            return h.angle.angle
        return self._axes_angle

    @property
    def heading_start(self) -> HeadingStart | None:
        """``dof=2``: the outcome of the last global search for δ (None before the first, and
        for a hinge)."""
        h = self._heading
        return h.start if isinstance(h, CausalTwoAxisHeading) else None

    def _use_axes(self, j1: FloatArray, j2: FloatArray) -> None:
        """Track with the hinge axes ``j1`` (S1), ``j2`` (S2) from now on."""
        if self.dof == 2:  # given axes only: built once
            self.axis1, self.axis2 = j1, j2
            self._two, self._axes_angle, h = online_two_axis.joint_and_heading(
                j1, j2, self.reference_quat_rel, self.settings, self._heading_params
            )
            self._heading, self._angle_open = h, h.angle
            return
        if self._heading is not None and float(j1 @ self.axis1) < 0:
            j1, j2 = -j1, -j2  # the same hinge: keep the direction already in use
        self.axis1, self.axis2 = j1, j2
        self._hinge = Hinge(j1, j2)  # the one hinge model, shared with the heading filter
        if self._heading is None:
            self._heading = CausalHeading(self._heading_params, self._hinge)
        else:
            self._heading.set_hinge(self._hinge)
        self._alpha_ref = self._hinge.reference_angle(self._zero)

    # --- one sample ---------------------------------------------------------------------------

    def update(
        self, gyr1: ArrayLike, acc1: ArrayLike, gyr2: ArrayLike, acc2: ArrayLike
    ) -> FloatArray:
        """Process one sample of each sensor; return ``q_S1_S2`` ``(4,)`` for it.

        The sensors' ``q_S1_S2`` of eq. (1) under either mount; with ``Settings.mount="soft"``
        the segments' is :attr:`quat_rel_segments` (as ``magfree stream`` writes it).

        Parameters
        ----------
        gyr1, acc1, gyr2, acc2 : (3,) array-like
            rad/s and m/s² in the sensor frames. A NaN value marks a dropout.
        """
        g1, a1, g2, a2 = online_inputs.sample(self.screen, gyr1, acc1, gyr2, acc2)
        return self._update_checked(g1, a1, g2, a2)

    def _update_checked(
        self, g1: FloatArray, a1: FloatArray, g2: FloatArray, a2: FloatArray
    ) -> FloatArray:
        """:meth:`update` of checked ``(3,)`` float arrays: the flow, then the axis estimate."""
        self.n += 1
        q = self._track_sample(g1, a1, g2, a2)
        if self.quat_rel_joint is not None:  # mount="soft", with the axes of this sample
            self.quat_rel_joint = mounting.project_one(self)
        if self._deltas is not None:
            self._deltas.add_one(self.heading_offset)
        if self._online is not None:
            self._online.after_sample(self.n, stepwise=True)
        online_notes.after_sample(self)  # the given axes' fit, the angle's news
        return q

    def _track_sample(
        self, g1: FloatArray, a1: FloatArray, g2: FloatArray, a2: FloatArray
    ) -> FloatArray:
        """The flow of one sample (dropouts, fusion, δ, eq. 1, outputs): sets the attributes."""
        h = self._heading
        ok1, ok2 = online_inputs.usable(self.screen, g1, a1, g2, a2)
        g1, a1, skip1, reset1 = self._gaps1.bridge_one(g1, a1, ok1)
        g2, a2, skip2, reset2 = self._gaps2.bridge_one(g2, a2, ok2)
        if reset1 or reset2:
            if reset1:
                self._fusion1.restart()
            if reset2:
                self._fusion2.restart()
            if h is not None:
                h.reset()
        if skip1 or skip2:
            self.quat1 = self.quat2 = _NAN4
            if not skip1:
                self.quat1 = self._fusion1.step(g1, a1)
            if not skip2:
                self.quat2 = self._fusion2.step(g2, a2)
            if self._estimator is not None:
                self._estimator.update(_NAN3, _NAN3, _NAN3, _NAN3, _NAN4, _NAN4)
            self.rest = False
            self.observability = math.nan
            if isinstance(h, CausalTwoAxisHeading):
                h.update(0.0, 0.0, 0.0)
                self._set_heading(h.x, h.P)
                self.observability = 0.0
                online_two_axis.no_output(self)
            elif h is not None:
                h.update(0.0, 0.0, _NAN4, _NAN4)
                self._set_heading(h.x if h.ref is not None else math.nan, h.P)
                self.observability = 0.0
            self.quat_rel = _NAN4
            self.joint_angle = self.residual = math.nan
            return self.quat_rel
        q1 = self._fusion1.step(g1, a1)
        q2 = self._fusion2.step(g2, a2)
        self.quat1, self.quat2 = q1, q2
        if self._estimator is not None:
            self._estimator.update(g1, a1, g2, a2, q1, q2)
        rest = self._fusion1.rest and self._fusion2.rest
        self.rest = rest
        if h is None:  # axes not known yet
            self.quat_rel = _NAN4
            self.joint_angle = self.residual = self.observability = math.nan
            self.heading_offset = self.rating = math.nan
            return self.quat_rel
        if isinstance(h, CausalTwoAxisHeading):
            assert self._two is not None
            return online_two_axis.step_one(self, h.joint, h, q1, q2, rest)
        return online_hinge.step_one(self, self._hinge, h, q1, q2, rest)

    def _set_heading(self, x: float, P: float) -> float:
        delta = math.atan2(math.sin(x), math.cos(x))
        self.heading_offset = delta
        self.heading_variance = P
        # a float here; with provisional axes, δ is also as uncertain as the axes make it
        self.rating = rating_from_variance(P + self._axes_var, self._heading_params)
        return delta

    # --- a chunk of samples -------------------------------------------------------------------

    def update_batch(
        self, gyr1: ArrayLike, acc1: ArrayLike, gyr2: ArrayLike, acc2: ArrayLike
    ) -> FloatArray:
        """Process ``n`` samples of each sensor; return ``q_S1_S2`` ``(n, 4)``.

        The sensors' ``q_S1_S2`` of eq. (1) under either mount; with ``Settings.mount="soft"``
        the segments' is ``last_chunk.quat_rel_segments``.

        The same numbers as ``n`` calls of :meth:`update` (up to rounding and quaternion
        sign). Only the quaternions are returned; **every per-sample output of the chunk** —
        joint angle, heading offset, rating, residual, δ variance, the 6D orientations — is
        in :attr:`last_chunk` (a :class:`StreamChunk` of ``(n,)`` / ``(n, 4)`` arrays), read
        it right after the call (the next call replaces it)::

            q = tracker.update_batch(g1, a1, g2, a2)
            angles = tracker.last_chunk.joint_angle  # (n,) rad, one per sample of the chunk
            rating = tracker.last_chunk.rating       # (n,) 0..1

        The scalar attributes (``joint_angle``, ``rating``, ...) hold the chunk's last sample.

        Parameters
        ----------
        gyr1, acc1, gyr2, acc2 : (n, 3) array-like
            rad/s and m/s² in the sensor frames; rows with a NaN value are dropouts.
        """
        g1, a1, g2, a2 = online_inputs.chunk(self.screen, gyr1, acc1, gyr2, acc2)
        n = len(g1)
        if n < _FEW_SAMPLES:  # the vectorised flow's set-up costs more than a loop of updates
            return online_chunks.by_samples(self, g1, a1, g2, a2)
        pieces = []
        online = self._online
        if online is None:
            pieces.append(mounting.project_chunk(self, self._track_piece(g1, a1, g2, a2)))
            self.n += n
        else:  # pieces that end where update() would start or take over an axis estimate
            # (or a check of given axes; the schedule runs for the whole stream)
            online.schedule_pending(self.n)
            a = 0
            while a < n:
                b = online.piece_end(self.n, a, n)
                piece = self._track_piece(g1[a:b], a1[a:b], g2[a:b], a2[a:b])
                if self._deltas is not None:
                    self._deltas.add(piece.heading_offset)
                pieces.append(mounting.project_chunk(self, piece))
                self.n += b - a
                a = b
                online.after_sample(self.n, stepwise=False)
        chunk = online_chunks.joined(pieces)
        self.last_chunk = chunk
        online_notes.after_chunk(self, chunk.residual)
        online_chunks.hold_last(self, chunk)
        return chunk.quat_rel

    def _track_piece(
        self, g1: FloatArray, a1: FloatArray, g2: FloatArray, a2: FloatArray
    ) -> StreamChunk:
        """The batch flow for samples that all use the same axes."""
        g1, a1, skip1, reset1 = self._gaps1.bridge(g1, a1)
        g2, a2, skip2, reset2 = self._gaps2.bridge(g2, a2)
        q1, rest1 = self._fusion1.run(g1, a1, skip1, reset1)
        q2, rest2 = self._fusion2.run(g2, a2, skip2, reset2)
        rest = rest1 & rest2
        finite = ~(skip1 | skip2)
        if self._estimator is not None:
            rows = np.concatenate((q1, q2, g1, a1, g2, a2), axis=1)
            if not finite.all():
                rows[~finite] = np.nan
            self._estimator.update_rows(rows)
        h = self._heading
        if h is None:  # axes not known yet: no output
            return online_chunks.no_output(q1, q2, rest)
        if isinstance(h, CausalTwoAxisHeading):
            assert self._two is not None
            return online_two_axis.process(self, h.joint, h, q1, q2, rest, reset1 | reset2)
        chunk = online_hinge.process(self, self._hinge, h, q1, q2, rest, reset1 | reset2)
        return online_provisional.rating(self, chunk)  # provisional axes: as in _set_heading

    def dropout_notes(self) -> list[str]:
        """What was done with dropouts so far, one sentence per sensor that had any."""
        return [self._gaps1.describe("sensor 1"), self._gaps2.describe("sensor 2")]
