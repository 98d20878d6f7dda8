"""The heading offset δ(t) of a two-axis joint: the hinge's filter with its own window solve.

The flow is the hinge's (``heading.py``); only the window statistics and the window solve
differ (:mod:`magfree.stages.two_axis`):

1. **Samples**: ``w_k``, ``d_k`` with the constraint ``Re(e^{iδ} w_k) + d_k = 0``.
2. **Windows**: the sums ``S1, S2, T, U`` of each window give its cost ``J(δ)``, gradient and
   Gauss-Newton curvature in closed form. A window is a measurement of δ only about a
   linearisation point ``δ_lin`` (the constraint has two roots per sample): the Gauss-Newton
   step gives the pseudo-measurement ``y = δ_lin − ½J'/H`` with information ``H`` (per unit
   constraint noise, ``info_scale / (1 − c0²)``: the residual as an angle), the window solve
   :func:`~magfree.stages.heading_two_axis_filter.solve_windows` (``heading_two_axis_filter.py``).
3. **Start**: a global search on the summed cost of a stretch of windows
   (``heading_two_axis_start.py``,
   :func:`~magfree.stages.heading_two_axis_start.global_minimum`: ``J`` is a trigonometric
   polynomial of order 2, so it has at most two local minima). The start is *ambiguous* when
   the rival minimum (or, with one minimum, the maximum) is not clearly deeper: the stretch is
   lengthened, and when no stretch decides, the outcome says so
   (:attr:`HeadingStart.ambiguous`) — the caller refuses to track. Causally the start is
   watched for a while: the rival minimum tracked beside the filter, which restarts on it
   when the data clearly prefer it (``heading_two_axis_watch.py``).
4. **Filter**: the same random walk, Kalman step, RTS smoother and rating as the hinge
   (``heading_filter.py``: :func:`~magfree.stages.heading_filter.kalman_step`,
   :func:`~magfree.stages.heading_filter.kalman_filter`,
   :func:`~magfree.stages.heading_filter.rts_smoother`). Causal: an extended Kalman filter,
   each window linearised at the prediction
   (:func:`~magfree.stages.heading_two_axis_filter.ekf_step`; re-linearising at the update
   changed nothing measurable: δ moves little within a window). Offline: that forward pass,
   smoothed, then re-linearised about the smoothed track, filtered and smoothed again
   (Gauss-Newton on the whole track). Both are vectorised
   (:func:`~magfree.stages.heading_two_axis_filter.filter_windows`), in
   ``heading_two_axis_filter.py``.
5. **Samples again**: as for the hinge (offline interpolated between window centres; causal
   the state after the last window that has ended).

Where the two axes are near vertical (``|w|`` small) the windows carry no information: δ is
held, its variance grows by the random walk and the rating falls, as for the hinge.

This module runs the flow offline (:func:`estimate_heading_two_axis`); causally it runs in
``heading_two_axis_causal.py`` (:class:`CausalTwoAxisHeading`). The names of those modules and
of the two it draws on are re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .heading import HeadingEstimate, _interpolate
from .heading_filter import INITIAL_VARIANCE, HeadingParams, rating_from_variance
from .heading_two_axis_causal import CHECK_SECONDS, CausalTwoAxisHeading, causal_heading_two_axis
from .heading_two_axis_filter import (
    COARSE,
    LINEAR_PASSES,
    MAX_STEP,
    ekf_step,
    filter_windows,
    information_scale,
    smoothed_track,
    solve_windows,
)
from .heading_two_axis_start import (
    GRID,
    MAX_START_STD,
    MIN_MARGIN,
    MIN_RATIO,
    START_SECONDS,
    HeadingStart,
    find_start,
    global_minimum,
)
from .two_axis import AngleSums, TwoAxisJoint

__all__ = [
    "CHECK_SECONDS",
    "COARSE",
    "GRID",
    "LINEAR_PASSES",
    "MAX_START_STD",
    "MAX_STEP",
    "MIN_MARGIN",
    "MIN_RATIO",
    "START_SECONDS",
    "CausalTwoAxisHeading",
    "HeadingStart",
    "MeasuredSegment",
    "TwoAxisHeadingEstimate",
    "causal_heading_two_axis",
    "ekf_step",
    "estimate_heading_two_axis",
    "filter_windows",
    "find_start",
    "global_minimum",
    "information_scale",
    "measure_segment",
    "smoothed_track",
    "solve_windows",
    "track_segment",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class TwoAxisHeadingEstimate(HeadingEstimate):
    """:class:`~magfree.stages.heading.HeadingEstimate` of a two-axis joint, with its start.

    ``observability`` is ``|w|`` (product of the horizontal projections of the two axes);
    ``start`` the global search that started the filter (δ is NaN when it was ambiguous).
    """

    start: HeadingStart | None = None


@dataclass(frozen=True)
class MeasuredSegment:
    """The measurements of one joint segment, for any angle between the axes.

    Attributes
    ----------
    n : int
        Samples.
    observability : (n,) array
        ``|w|`` per sample.
    sums : AngleSums
        The window statistics (:meth:`~magfree.stages.two_axis.TwoAxisJoint.angle_sums`).
    c0 : float
        The ``c0`` of the joint the start was searched with.
    start : HeadingStart or None
        The global search at ``c0`` (None: not one complete window).
    """

    n: int
    observability: FloatArray
    sums: AngleSums
    c0: float
    start: HeadingStart | None


def measure_segment(
    q_E1_S1: FloatArray,
    q_E2_S2: FloatArray,
    joint: TwoAxisJoint,
    params: HeadingParams,
    rest: BoolArray | None = None,
) -> MeasuredSegment:
    """The measurements of two 6D orientations ``(N, 4)`` and the start of their δ at the
    joint's angle (the first half of :func:`estimate_heading_two_axis`)."""
    w, d = joint.measurements(q_E1_S1, q_E2_S2)
    sums = joint.angle_sums(w, d, params.block, params.rest_information, rest)
    start = None
    if len(sums):
        start = find_start(sums.at(joint.c0), information_scale(joint, params), params)
    return MeasuredSegment(len(q_E1_S1), np.abs(w), sums, joint.c0, start)


def estimate_heading_two_axis(
    q_E1_S1: FloatArray,
    q_E2_S2: FloatArray,
    joint: TwoAxisJoint,
    params: HeadingParams,
    rest: BoolArray | None = None,
    passes: int = 1,
) -> TwoAxisHeadingEstimate:
    """Offline heading offset δ(t) of two 6D orientations ``(N, 4)`` from the 2-DoF constraint.

    Parameters
    ----------
    q_E1_S1, q_E2_S2 : (N, 4) arrays
        6D orientations of the two sensors.
    joint : TwoAxisJoint
    params : HeadingParams
        The hinge's heading parameters (``Settings.heading_params``).
    rest : (N,) bool array, optional
        Both sensors at rest (their samples count ``rest_information``).
    passes : int
        Re-linearisations of the whole smoothed track after the forward pass (default 1: the
        forward pass linearised at filtered, not smoothed, estimates; more changed the DIODEM
        and simulated errors by less than 0.01°).

    Returns
    -------
    TwoAxisHeadingEstimate
        δ NaN (variance ``INITIAL_VARIANCE``) everywhere when the start was ambiguous
        (``start.ambiguous``).
    """
    seg = measure_segment(q_E1_S1, q_E2_S2, joint, params, rest)
    return track_segment(seg, joint, params, passes)


def track_segment(
    seg: MeasuredSegment, joint: TwoAxisJoint, params: HeadingParams, passes: int = 1
) -> TwoAxisHeadingEstimate:
    """The offline δ of a :class:`MeasuredSegment` with ``joint`` (its angle between the axes
    may differ from the one the segment was measured with: the start is then searched anew);
    the second half of :func:`estimate_heading_two_axis`."""
    n, obs, start = seg.n, seg.observability, seg.start
    if start is None:
        return _estimate(np.full(n, np.nan), np.full(n, INITIAL_VARIANCE), params, obs, None)
    sums = seg.sums.at(joint.c0)
    scale = information_scale(joint, params)
    if joint.c0 != seg.c0:
        start = find_start(sums, scale, params)
    if start.ambiguous:
        return _estimate(np.full(n, np.nan), np.full(n, INITIAL_VARIANCE), params, obs, start)
    xs, Ps, y, info = smoothed_track(sums, scale, params, start.delta, passes)
    delta, var = _interpolate(xs, Ps, n, params.block)
    return _estimate(delta, var, params, obs, start, y, info)


def _estimate(
    delta: FloatArray,
    var: FloatArray,
    params: HeadingParams,
    observability: FloatArray,
    start: HeadingStart | None,
    y: FloatArray | None = None,
    info: FloatArray | None = None,
) -> TwoAxisHeadingEstimate:
    return TwoAxisHeadingEstimate(
        delta=np.angle(np.exp(1j * delta)),
        variance=var,
        rating=rating_from_variance(var, params),
        window_delta=np.empty(0) if y is None else y,
        window_info=np.empty(0) if info is None else info,
        observability=observability,
        start=start,
    )
