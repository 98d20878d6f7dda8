"""Given hinge axes refined from the motion, when the motion identifies them.

The hinge constraint reads axes that are off the real hinge as heading: δ turns to make the
wrong axes fit, and the relative orientation is off by about the misfit (the same as a wrong
angle between the axes of a two-axis joint, :mod:`magfree.stages.two_axis_angle`, of which this
is the hinge's twin). Axes taken from CAD, a strap or anatomical conventions are rarely exact:
the DIODEM arm's hinges are 1–2° off their nominal axes. The given axes are therefore refined:

- the cost (A1) of the axis estimation (:mod:`magfree.stages.axes`: chunks of a few seconds,
  one heading offset each, eliminated) is minimised by Levenberg-Marquardt *from the given
  axes*, on the chunks of the tracker's own orientations. Started there, it finds the hinge
  nearest to them, so the sign pairing the user gave is kept (the flipped pairing is a
  different hinge, 180° away);
- its standard deviation is the estimator's (chunk-clustered sandwich plus a model-error
  floor, ``axes_solve._axis_std``);
- the four quarters of the recording (its chunks in time order, those at rest left out: a
  rest makes no quarter of its own) are refined again from the whole recording's axes; their
  scatter (the standard error of their mean, per axis) is added to the standard deviation.
  Axes that fit the whole recording on average but not each part — a joint with play, a
  sensor whose mounting moves with the pose — give quarters that disagree, as the quarter
  check of the 2-DoF angle does;
- the refinement is used when the joint moved, the standard deviation is at most
  ``Settings.axes_refine_max_std_deg``, neither axis moved more than
  ``Settings.axes_refine_max_change_deg`` and at least one moved by more than twice its
  standard deviation (``AGREE_STD``); otherwise the given axes are kept and
  :attr:`AxesRefinement.reason` says why.
  An axis the motion contradicts by more than the limit is a warning (check the axes); a
  motion that does not identify them, or given axes it agrees with, a note only (exact axes
  stay exactly as given: a refinement within its own uncertainty would only add its error).
  With a soft mount declared (``Settings.mount="soft"``) a contradiction up to
  ``SOFT_TURN_DEG`` is a note too (:attr:`AxesRefinement.turned`): sensors on soft tissue sit
  turned on their segments (DIODEM's foam-mounted sensors by 7–10°), so their own hinge axes
  differ from the segments' given ones, and the given axes are the right model of the
  segments the soft mount projects onto; farther, a wrong axis or frame is the likelier cause
  and it stays a warning.

The joint angle's zero stays the user's: the zero pose is the pose in which the given axes'
hinge frames coincide (or the user's reference pose), and the joint angle about the refined
axes is counted from it (:func:`zero_pose`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .. import quat
from . import axes_moments
from ._steps import Stepwise
from ._threads import one_blas_thread
from .axes_estimator import HingeAxisEstimator
from .axes_sign import angle_deg
from .axes_solve import _axis_std
from .constraint import HingeFrames

FloatArray = NDArray[np.float64]

PARTS = 4  # the chunks are cut into this many parts in time order to see whether they agree
AGREE_STD = 2.0  # given axes within this many standard deviations of the estimate agree with it
# with a soft mount declared, given axes contradicted by up to this much (deg, either axis) are a
# note, not a warning: skin- and foam-mounted sensors sit turned on the segments by 5–15°
# (DIODEM foam 7–10°); beyond it a wrong axis, sign or frame (45–180°) is the likelier cause
SOFT_TURN_DEG = 20.0
# a chunk whose tilt varies less than this (its score: 1 − |mean vertical|, summed over the two
# sensors; about 0.8° of tilt) is at rest: it makes no part of the quarter check
REST_SCORE = 1e-4

_NAN2 = (math.nan, math.nan)


def _nan3() -> FloatArray:
    return np.full(3, np.nan)


@dataclass(frozen=True)
class AxesRefinement:
    """The hinge axes given, refined from the motion, and which were used.

    Attributes
    ----------
    axis1, axis2 : (3,) arrays
        The axes the tracker used: the refined ones when :attr:`refined`, else the given.
    given1, given2 : (3,) arrays
        The given axes (unit), ``given1`` in S1, ``given2`` in S2.
    estimate1, estimate2 : (3,) arrays
        The axes refined from the motion (NaN when not computed: switched off, too little
        data); their signs those of the given axes.
    moved_deg : (2,) array
        Angle between each given axis and its estimate, deg (NaN when not computed).
    std_deg : (2,) array
        Standard deviation of each estimated axis, deg: the estimator's, with the scatter of
        the recording's quarters added (NaN when not computed).
    quarters_deg : (2,) array
        Largest angle between a quarter's estimate and the whole recording's, per axis, deg
        (NaN when the whole recording alone did not identify the axes: not checked).
    refined : bool
        Whether :attr:`axis1`, :attr:`axis2` are the estimates.
    reason : str
        Why the given axes were kept ('' when switched off); when refined, '' (online: why a
        later check did not confirm the refined axes, which stay in use).
    contradicted : bool
        The motion identifies axes beyond ``max_change_deg`` of the given ones: the reason is
        a warning (check the axes), not a note (online, refined: the latest check found it).
    turned : bool
        A soft mount was declared and the motion shows the sensors' hinge axes beyond
        ``max_change_deg`` but within ``SOFT_TURN_DEG`` of the given ones: the sensors sit
        turned on the segments; the given axes kept, a note (not :attr:`contradicted`).
    agrees : bool
        The motion identifies the axes and the given ones are within ``AGREE_STD`` standard
        deviations of the estimate (each axis): kept, the output unchanged.
    motion_deg : float
        Spread of the joint angle over the chunks the check used, deg (NaN when not
        computed); below ``AxisSettings.min_joint_motion_deg`` the joint barely moved and the
        check could not judge the axes.
    online : bool
        Whether the estimate is the online one (causal tracking).
    time_s : float
        Online: the time of the input (s from the first sample) from which refined axes are
        used (later refreshes may refine them further; the figures above are the latest);
        else when this check was made. NaN offline.
    dof : int
        1: hinge axes; 2: the axes of a two-axis joint (:mod:`magfree.stages.two_axis_refine`,
        offline only).
    """

    axis1: FloatArray
    axis2: FloatArray
    given1: FloatArray
    given2: FloatArray
    estimate1: FloatArray = field(default_factory=_nan3)
    estimate2: FloatArray = field(default_factory=_nan3)
    moved_deg: FloatArray = field(default_factory=lambda: np.array(_NAN2))
    std_deg: FloatArray = field(default_factory=lambda: np.array(_NAN2))
    quarters_deg: FloatArray = field(default_factory=lambda: np.array(_NAN2))
    refined: bool = False
    reason: str = ""
    contradicted: bool = False
    turned: bool = False
    agrees: bool = False
    motion_deg: float = math.nan
    online: bool = False
    time_s: float = math.nan
    dof: int = 1

    @property
    def _name(self) -> str:
        return "hinge axes" if self.dof == 1 else "joint axes"

    @property
    def method(self) -> str:
        """``"refined"`` or ``"given"``."""
        return "refined" if self.refined else "given"

    def summary(self) -> str:
        """One line: what was used and how far the refinement moved the axes."""
        if self.refined:
            m, s = self.moved_deg, self.std_deg
            return (
                f"{self._name} refined from the motion{self._when()}: axis1 "
                f"moved {m[0]:.2f}°, axis2 {m[1]:.2f}° (± {s[0]:.2f}°, {s[1]:.2f}°)"
            ) + (f"; {self.reason}" if self.reason else "")
        if self.reason:
            return f"{self._name}: the given ones kept ({self.reason})"
        return f"{self._name}: the given ones (not refined)"

    def _when(self) -> str:
        if not self.online:
            return ""
        return f" (online, from {self.time_s:.1f} s)" if math.isfinite(self.time_s) else " (online)"

    def message(self) -> str:
        """One line for the result's warnings: when the motion contradicts the given axes,
        when they were refined by more than their own uncertainty (at least 0.5°), or (online)
        when a later check did not confirm the refined axes in use; else ''.

        A motion that merely does not identify the axes is no warning (:attr:`reason` says
        why, and the output metadata records it)."""
        if self.refined and self.reason:  # online: a later check did not confirm them
            return self.summary() + "; tracked with the refined axes"
        if self.contradicted:
            return f"{self._name}: the given ones kept ({self.reason})"
        if self.refined and np.max(self.moved_deg - np.maximum(0.5, 3 * self.std_deg)) > 0:
            return self.summary() + "; tracked with the refined axes"
        return ""


def quarter_scatter(spread: FloatArray, parts: int) -> FloatArray:
    """The standard error of the mean of ``parts`` per-part axis estimates, deg ``(2,)``, from
    ``spread``, the sum of their squared distances (deg²) from the whole recording's; zeros with
    fewer than two parts. Added to the estimator's own std (``np.hypot``) by both joint types'
    refinements."""
    if parts < 2:
        return np.zeros(2)
    return np.sqrt(spread / (parts - 1)) / math.sqrt(parts)


def given(axis1: FloatArray, axis2: FloatArray, reason: str = "") -> AxesRefinement:
    """The given axes, not refined (``reason`` why, '' when switched off)."""
    j1, j2 = np.asarray(axis1, float), np.asarray(axis2, float)
    return AxesRefinement(axis1=j1, axis2=j2, given1=j1, given2=j2, reason=reason)


def zero_pose(axis1: FloatArray, axis2: FloatArray) -> FloatArray:
    """``q_S1_S2`` ``(4,)`` in which the hinge frames of ``axis1``, ``axis2`` coincide: the
    joint angle's default zero (``q_S1_H1 ⊗ inverse(q_S2_H2)``)."""
    f = HingeFrames.from_axes(np.asarray(axis1, float), np.asarray(axis2, float))
    return quat.multiply(f.q_S1_H1, quat.conj(f.q_S2_H2))


def refine_axes(
    estimator: HingeAxisEstimator,
    axis1: FloatArray,
    axis2: FloatArray,
    max_std_deg: float,
    max_change_deg: float,
    soft_mount: bool = False,
) -> AxesRefinement:
    """The given axes refined on the chunks of ``estimator`` (fed with the tracker's own
    orientations), and whether to use them (module docstring): :class:`RefineSteps` run to
    its end (offline; the online tracker runs its steps).

    Parameters
    ----------
    estimator : HingeAxisEstimator
        Fed with the recording (or the stream so far) and its 6D orientations.
    axis1, axis2 : (3,) arrays
        The given unit axes, in S1 and S2, with the user's sign pairing.
    max_std_deg, max_change_deg : float
        The refinement is used when its standard deviation is at most ``max_std_deg``,
        neither axis moved more than ``max_change_deg`` (deg) and one moved by more than
        ``AGREE_STD`` times its standard deviation.
    soft_mount : bool
        A soft mount is declared: a contradiction within ``SOFT_TURN_DEG`` is a note
        (:attr:`AxesRefinement.turned`), not a warning.

    Returns
    -------
    AxesRefinement
    """
    steps = RefineSteps(estimator, axis1, axis2, max_std_deg, max_change_deg, soft_mount=soft_mount)
    steps.run()
    return steps.result


def _parts(chunks: list) -> list[NDArray[np.intp]]:
    """The chunks' indices cut into ``PARTS`` runs of equal count in time order, chunks at rest
    left out (their tilt barely varies, score < ``REST_SCORE``): a rest would make a part of
    its own, whose axes are anything (a stream that began at rest is no joint that changes
    its hinge). All chunks when fewer than ``PARTS`` moved."""
    index = np.arange(len(chunks))
    moving = index[[float(c.score) >= REST_SCORE for c in chunks]]
    return np.array_split(moving if len(moving) >= PARTS else index, PARTS)


class RefineSteps(Stepwise[AxesRefinement]):
    """:func:`refine_axes` in bounded steps (the online tracker advances it one step per
    sample, as the online axis estimate): the first makes the problem on the chunks (one pass
    over their samples), each later one a cost or a linearization from their moments
    (:mod:`magfree.stages.axes_moments`); it works on the chunks kept when it is made.
    Parameters as :func:`refine_axes`; ``online`` marks the result as the online estimate,
    made at ``time_s`` (s); ``cache`` (a dict the caller keeps between the checks on one
    estimator's chunks) keeps each chunk's part of the problem (``axes_moments.problems``)."""

    def __init__(
        self,
        estimator: HingeAxisEstimator,
        axis1: FloatArray,
        axis2: FloatArray,
        max_std_deg: float,
        max_change_deg: float,
        online: bool = False,
        time_s: float = math.nan,
        soft_mount: bool = False,
        cache: dict[tuple[int, int], axes_moments.ChunkParts] | None = None,
    ) -> None:
        super().__init__(one_blas_thread)
        self._soft = soft_mount
        self._cache = cache
        self._g1 = np.asarray(axis1, float)
        self._g2 = np.asarray(axis2, float)
        self._chunks = estimator.kept_chunks()
        self._rate_d = estimator.decimated_rate
        self._s = estimator.settings
        self._limits = (max_std_deg, max_change_deg)
        self._when = {"online": online, "time_s": time_s}

    def start(self) -> bool:
        g1, g2, s = self._g1, self._g2, self._s
        # chunks at rest carry nothing about the axes: with fewer than PARTS that moved, no
        # fit (a check during a long rest costs nothing)
        moving = sum(float(c.score) >= REST_SCORE for c in self._chunks)
        if moving < PARTS:
            secs = moving * s.chunk_duration
            return self.finish(
                AxesRefinement(
                    axis1=g1,
                    axis2=g2,
                    given1=g1,
                    given2=g2,
                    **self._when,
                    reason=(
                        f"about {secs:g} s of motion, too little to check a refinement on "
                        f"{PARTS} parts of {s.chunk_duration:g} s or more"
                    ),
                )
            )
        # the fits from the chunks' moments: a step costs O(chunks), not a pass over the samples
        self._prob, self._mom = axes_moments.problems(self._chunks, self._rate_d, self._cache)
        self._fit = self._mom.refine(g1, g2, s.max_iterations)
        return self.call(self._fit, self._whole)

    def _whole(self, fit: tuple[FloatArray, FloatArray, float]) -> bool:
        self._j1, self._j2, _ = fit
        lin = self._fit.final_lin  # the fit's own at its result, if it made one there
        if lin is None:
            lin = self._mom.linearize(self._j1, self._j2)
        self._formal = _axis_std(lin, self._prob, self._s)[0]
        self._motion = self._prob.joint_motion_deg(lin)
        # the quarters, each refined from the whole recording's axes; not needed when the
        # whole alone does not identify the axes (they only add to the std)
        self._parts = _parts(self._chunks)
        self._spread = np.zeros(2)
        self._worst = np.full(2, np.nan)
        if not np.max(self._formal) <= self._limits[0]:
            self._parts = []
        return self.pause(self._next_part)

    def _next_part(self) -> bool:
        if not self._parts:
            return self._verdict()
        part = self._parts.pop(0)
        sub = self._mom.subset(part)
        return self.call(sub.refine(self._j1, self._j2, self._s.max_iterations), self._part)

    def _part(self, fit: tuple[FloatArray, FloatArray, float]) -> bool:
        d = np.array([angle_deg(self._j1, fit[0]), angle_deg(self._j2, fit[1])])
        self._spread += d * d
        self._worst = np.fmax(self._worst, d)
        return self.pause(self._next_part)

    def _verdict(self) -> bool:
        g1, g2, j1, j2, s = self._g1, self._g2, self._j1, self._j2, self._s
        max_std_deg, max_change_deg = self._limits
        formal, worst, motion = self._formal, self._worst, self._motion
        scatter = quarter_scatter(self._spread, PARTS)
        std = np.hypot(formal, scatter)
        moved = np.array([angle_deg(g1, j1), angle_deg(g2, j2)])
        out = {
            "given1": g1,
            "given2": g2,
            "estimate1": j1,
            "estimate2": j2,
            "moved_deg": moved,
            "std_deg": std,
            "quarters_deg": worst,
            "motion_deg": float(motion),
            **self._when,
        }
        keep = {"axis1": g1, "axis2": g2}
        if float(g1 @ j1) < 0 or float(g2 @ j2) < 0:  # not from a local refinement; never taken
            why = "the refinement ran to the other sign pairing"
            return self.finish(AxesRefinement(**keep, **out, reason=why))
        if motion < s.min_joint_motion_deg:
            why = (
                f"the joint barely moved (joint angle spread {motion:.1f}° < "
                f"{s.min_joint_motion_deg:g}°)"
            )
            return self.finish(AxesRefinement(**keep, **out, reason=why))
        est = f"{moved[0]:.1f}° and {moved[1]:.1f}° from the given ones ± {np.max(std):.1f}°"
        if not np.max(std) <= max_std_deg:
            if np.nanmax(worst, initial=0.0) > max_std_deg or np.max(scatter) > np.max(formal):
                why = (
                    f"the {PARTS} parts of the recording give axes up to {np.max(worst):.1f}° "
                    "apart: the joint does not fit one hinge throughout (play, or sensors that "
                    "move on the segments)"
                )
            elif np.isnan(worst).all():  # the quarters not checked: the whole alone is unsure
                why = (
                    "the axes need to tilt in varied ways for it, or the joint does not fit "
                    "one hinge throughout (play, or sensors that move on the segments)"
                )
            else:
                why = "the axes need to tilt in varied ways for it"
            reason = (
                f"the motion does not identify the axes: refined {est}, more than the "
                f"{max_std_deg:g}° accepted; {why}"
            )
            return self.finish(AxesRefinement(**keep, **out, reason=reason))
        if np.max(moved) > max_change_deg and self._soft and np.max(moved) <= SOFT_TURN_DEG:
            reason = (
                f"the motion shows the sensors' hinge axes {est}: with the soft mount declared, "
                "read as sensors that sit turned on the segments (the given axes are the "
                "segments' and stay the joint model)"
            )
            return self.finish(AxesRefinement(**keep, **out, reason=reason, turned=True))
        if np.max(moved) > max_change_deg:
            reason = (
                f"the motion shows hinge axes {est}, more than the {max_change_deg:g}° a "
                "refinement may move them: check the axes (a wrong axis or frame, or sensors "
                "that move on the segments)"
            )
            return self.finish(AxesRefinement(**keep, **out, reason=reason, contradicted=True))
        if (moved <= AGREE_STD * std).all():  # the given axes are as good as the motion tells
            reason = (
                f"they agree with the motion: refined {moved[0]:.2f}° and {moved[1]:.2f}° from "
                f"them, within {AGREE_STD:g} standard deviations ({std[0]:.2f}°, {std[1]:.2f}°)"
            )
            return self.finish(AxesRefinement(**keep, **out, reason=reason, agrees=True))
        return self.finish(AxesRefinement(axis1=j1, axis2=j2, refined=True, **out))
