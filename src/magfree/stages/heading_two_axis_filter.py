"""The window solve and filter of a two-axis joint's heading offset δ: per window, vectorised.

The 2-DoF twin of ``heading_filter.py``'s window solve: a window is a measurement of δ only
about a linearisation point ``δ_lin`` (the constraint has two roots per sample). The
Gauss-Newton step gives the pseudo-measurement ``y = δ_lin − ½J'/H`` with information ``H``
(per unit constraint noise, :func:`information_scale`: the residual as an angle),
:func:`solve_windows`. The causal filter is an extended Kalman filter, each window linearised
at the prediction (:func:`ekf_step`, one window in plain floats; :func:`filter_windows`, its
vectorised twin); offline :func:`smoothed_track` smooths that forward pass, then re-linearises
about the smoothed track (Gauss-Newton on the whole track). The random walk, Kalman step and
RTS smoother are the hinge's (:mod:`magfree.stages.heading_filter`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import heading_filter as hf
from .heading_filter import INITIAL_VARIANCE, HeadingParams
from .two_axis import TwoAxisJoint, WindowSums

FloatArray = NDArray[np.float64]

MAX_STEP = 0.5  # rad: largest Gauss-Newton step of one window's pseudo-measurement
LINEAR_PASSES = 2  # vectorised passes of filter_windows (1: the twins agree to 1e-5 rad only)
COARSE = 16  # windows per step of the causal filter's first, plain pass (filter_windows)


def information_scale(joint: TwoAxisJoint, params: HeadingParams) -> float:
    """Information per unit Gauss-Newton curvature, 1/rad² (the residual ``r`` as an angle)."""
    return params.info_scale / (joint.s0 * joint.s0)


def solve_windows(
    sums: WindowSums, delta_lin: FloatArray, scale: float
) -> tuple[FloatArray, FloatArray]:
    """Each window's pseudo-measurement about ``delta_lin`` ``(M,)``: ``y`` (rad) and information.

    The Gauss-Newton step ``−½J'/H`` (at most ``MAX_STEP``); information ``H · scale``, 0 where
    the window has none. The 2-DoF twin of the hinge's
    :func:`~magfree.stages.heading_filter.solve_windows`.
    """
    g, H = TwoAxisJoint.gradient_curvature(sums, delta_lin)
    ok = H > 1e-12
    step = np.where(ok, np.clip(-g / np.where(ok, H, 1.0), -MAX_STEP, MAX_STEP), 0.0)
    return delta_lin + step, np.where(ok, H * scale, 0.0)


def ekf_step(
    x: float, P: float, S1: float, S2: complex, T: complex, scale: float, q: float
) -> tuple[float, float]:
    """One window of the causal filter: predict, then update linearised at the prediction.

    The window's pseudo-measurement (:func:`solve_windows` for one window, in plain floats) at
    the prediction ``x``, then the hinge's Kalman step
    (:func:`~magfree.stages.heading_filter.kalman_step`). Without information in the window
    only the prediction.
    """
    g, H = TwoAxisJoint.gradient_curvature_1(S1, S2, T, x)
    if not H > 1e-12:
        return x, P + q
    step = max(-MAX_STEP, min(MAX_STEP, -g / H))
    return hf.kalman_step(x, P, x + step, H * scale, q)


def filter_windows(
    sums: WindowSums,
    scale: float,
    params: HeadingParams,
    x: float,
    P: float,
    passes: int = LINEAR_PASSES,
) -> tuple[FloatArray, FloatArray]:
    """The causal filter over the windows from ``x``, ``P``: δ and variance after each ``(M,)``.

    The vectorised twin of :func:`ekf_step` window by window (which it runs itself for a few
    windows). Causal at every step: first the same steps on groups of ``COARSE`` windows (their
    sums, the drift of ``COARSE`` windows), whose state before each group is the linearisation
    point of its windows; then the hinge's :func:`~magfree.stages.heading_filter.kalman_filter`
    over all windows, twice — the second time each window linearised at the first pass's state
    after the window before it, the prediction as :func:`ekf_step` has it. The linearisation
    points of the two forms differ by what δ moves within a group (a few hundredths of a
    degree), the results by its square (tested: within 1e-6 rad).
    """
    m = len(sums)
    S1, S2, T = sums.S1, sums.S2, sums.T
    if m < 4 * COARSE:  # a few windows: the plain steps cost less than the set-up
        xs, Ps = [0.0] * m, [0.0] * m
        for i, (a, b, c) in enumerate(zip(S1.tolist(), S2.tolist(), T.tolist(), strict=True)):
            x, P = ekf_step(x, P, a, b, c, scale, params.q)
            xs[i], Ps[i] = x, P
        return np.array(xs), np.array(Ps)
    g = m // COARSE
    cut = g * COARSE

    def groups(v: NDArray) -> list:
        return v[:cut].reshape(g, COARSE).sum(axis=1).tolist()

    before = [0.0] * (g + 1)
    xc, Pc = x, P
    for i, (a, b, c) in enumerate(zip(groups(S1), groups(S2), groups(T), strict=True)):
        before[i] = xc
        xc, Pc = ekf_step(xc, Pc, a, b, c, scale, params.q * COARSE)
    before[g] = xc  # the windows after the last whole group
    lin = np.repeat(np.array(before), [COARSE] * g + [m - cut])
    xs = Ps = lin
    for _ in range(passes):
        y, info = solve_windows(sums, lin, scale)
        xs, Ps = hf.kalman_filter(y, info, params, x, P)
        lin = np.concatenate(([x], xs[:-1]))
    return xs, Ps


def smoothed_track(
    sums: WindowSums, scale: float, params: HeadingParams, start: float, passes: int = 1
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The offline δ track of the windows ``sums`` from the start δ ``start`` (rad).

    The forward pass (:func:`filter_windows`), smoothed, then ``passes`` re-linearisations
    about the smoothed track, each filtered and smoothed (Gauss-Newton on the whole track).
    Returns the smoothed δ and variance per window and the last pass's pseudo-measurements
    ``y`` and their information ``(M,)``.
    """
    # one vectorised pass: the smoothed track is re-linearised below anyway (the second pass,
    # which makes the causal twins agree to 1e-6 rad, changed the offline error by < 0.01°)
    x, P = filter_windows(sums, scale, params, start, INITIAL_VARIANCE, passes=1)
    xs, Ps = hf.rts_smoother(x, P, params)
    y = info = x
    for _ in range(passes):  # Gauss-Newton on the whole track: linearise, filter, smooth
        y, info = solve_windows(sums, xs, scale)
        x, P = hf.kalman_filter(y, info, params, start, INITIAL_VARIANCE)
        xs, Ps = hf.rts_smoother(x, P, params)
    return xs, Ps, y, info
