"""The angle between the two axes of a two-axis joint, estimated from the motion (offline).

The 2-DoF constraint ``a · R_z(δ) b = c0`` (:mod:`magfree.stages.two_axis`) depends on the
given axes through one number only: ``c0 = cos θ``, θ the angle between ``j1`` and
``j2' = q_ref j2``. Axes taken from CAD, a strap or anatomical conventions are rarely exact
(the DIODEM arm's "perpendicular" axes are 87.7° apart), and the constraint reads a wrong θ as
heading: δ turns to make the wrong angle fit, and the relative orientation is off by about the
misfit. θ is estimated here as a profile likelihood:

- with the per-sample ``p = a_z b_z`` and ``w`` (``d = p − c``), the window sums of the cost at
  any ``c`` are linear in ``c`` and ``c²`` (:class:`~magfree.stages.two_axis.AngleSums`), so one
  pass over the samples serves every candidate; the windows are summed to ``GROUP_SECONDS``
  (δ held within a group);
- ``Φ(θ) = ½ Σ info·J_k(δ_k) + ½ Σ (Δδ)² / q`` is the negative log-posterior of the δ track
  with the random walk as prior (:func:`profile_cost` evaluates it, δ profiled out by
  Gauss-Newton passes of the offline track); its minimum over θ and the δ tracks together is
  found by Gauss-Newton on both at once (:func:`joint_fit`): per window the residuals are linear
  in ``c = cos θ`` with slope −1, so the window sums give every block of the normal equations;
  the δ block is tridiagonal (the random walk), solved banded, and ``c`` by its Schur
  complement, whose inverse is the variance of ``c`` for the nominal constraint noise (scaled
  up when the residuals are larger). Three to five iterations from the track at the given
  angle; the same minimum as Newton steps on parabolas of ``Φ`` (the former method: within
  1e-3°, std within 1–10 %), at a quarter of the cost;
- the four quarters of the recording show what the residuals do not: a joint that fits no
  fixed angle (axes off the real ones, not only their angle) gives quarters that disagree. A
  quarter's minimum is its windows' share of the gradient and curvature in ``c`` along the
  tracks' sensitivity ``dδ/dc`` (the random walk couples the quarters only near their
  borders); their scatter (the standard error of their mean) is added to the standard
  deviation. Simulated joints whose first axis is 2–6° off (the angle estimate then absorbs
  most of the misfit: error 4.5° → 0.25°) give a scatter well below the curvature's std;
  DIODEM's seg2–seg4 (real hinges several degrees off nominal) quarters of 76–89°.

The estimate is used only when the motion identifies it (std at most
``Settings.axes_angle_max_std_deg``: both axes must tilt out of the horizontal in varied ways;
planar motion leaves θ and δ confounded), when it is within
``Settings.axes_angle_max_change_deg`` of the given angle (otherwise the given angle is kept
and :attr:`AxesAngle.reason` says why), and when it contradicts the given angle (more than
``AGREE_STD`` standard deviations from it; otherwise the given angle is kept without a
word). About 1 ms for 10 min of motion (600 groups). The causal tracker runs the same
estimate on the data so far (:mod:`magfree.stages.two_axis_angle_online`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solveh_banded

from . import heading_filter as hf
from . import heading_two_axis as h2
from .heading_filter import INITIAL_VARIANCE, HeadingParams
from .two_axis import AngleSums, TwoAxisJoint, WindowSums

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

MAX_SEARCH_DEG = 15.0  # the search interval about the given angle, deg (each side)
TOLERANCE_DEG = 0.05  # the Gauss-Newton iterations stop after a step below this, deg
MAX_ITERATIONS = 8
PROFILE_PASSES = 2  # Gauss-Newton passes on the δ track per evaluation of Φ (profile_cost)
PARTS = 4  # the windows are cut into this many parts to see whether they agree
GROUP_SECONDS = 1.0  # the profile is evaluated on windows summed to this length, s
# the estimate replaces the given angle only when it differs by more than this many of its
# standard deviations: an estimate that agrees with the given angle would only add its own
# error (a simulated 90° chain: 0.13° → 0.17° offline, 0.29 → 0.38° causal with 90.18 ± 0.62°)
AGREE_STD = 2.0
# ... and it contradicts the given angle (track refuses) when it lies at the search's edge
# (MAX_SEARCH_DEG from it) and more than this many standard deviations from it (or every
# quarter beyond Settings.axes_angle_max_change_deg on the same side). Measured: hinges tracked
# with 2-DoF axes whose angle is 31–133° off: 105° ± 0.9–15° at the edge, quarters 119–180°
# (errors 40–117°); DIODEM's real joints at most 12.8° off the nominal 90° (offline 77.2° ±
# 4.8°; causally after 37 s 78.4° ± 0.7°, quarters 78–79°: hence the edge, not the std alone)
CONTRADICT_STD = 5.0
EDGE_TOLERANCE = 1e-9  # rad: an estimate this close to a bound of the search is at its edge


@dataclass(frozen=True)
class AxesAngle:
    """The angle between the two axes of a two-axis joint: given, and estimated from the motion.

    Attributes
    ----------
    angle_deg : float
        The angle the tracker used, deg (the estimate when :attr:`estimated`, else the given).
    given_deg : float
        The angle of the given axes (and zero pose), ``acos(axis1 · q_ref axis2)``, deg.
    estimate_deg, std_deg : float
        The estimate from the motion and its standard deviation, deg (NaN when not estimated:
        switched off, a given angle, or no segment whose heading could start).
    estimated : bool
        Whether :attr:`angle_deg` is the estimate.
    reason : str
        Why the given angle was kept ('' when the estimate is used, or when the user gave it).
    since_s : float
        Causal: the time from which the estimate was used, s (the samples before kept the
        given angle: nothing in the past changes); NaN offline, where it is used throughout.
    contradicted : bool
        The motion contradicts the given angle (far beyond its uncertainty and the change
        accepted): the axes do not fit the joint, and :func:`magfree.track` refuses.
    """

    angle_deg: float
    given_deg: float
    estimate_deg: float = math.nan
    std_deg: float = math.nan
    estimated: bool = False
    reason: str = ""
    since_s: float = math.nan
    contradicted: bool = False

    @property
    def method(self) -> str:
        """``"estimated"`` or ``"given"``."""
        return "estimated" if self.estimated else "given"

    def refusal(self) -> str:
        """The one-line reason :func:`magfree.track` refuses with when :attr:`contradicted`."""
        return (
            f"axis1/axis2: the given angle between the joint axes, {self.given_deg:.1f}°, does "
            f"not fit the motion ({self.reason}); no output"
        )

    def message(self) -> str:
        """One line for the result's warnings when the estimate was computed but not used, or
        when it was used and differs from the given angle by more than its own uncertainty."""
        if self.reason:
            return (
                f"angle between the joint axes: the given {self.given_deg:.1f}° kept "
                f"({self.reason})"
            )
        if self.estimated and not math.isnan(self.since_s):
            return (
                f"angle between the joint axes estimated causally: {self.angle_deg:.2f}° "
                f"± {self.std_deg:.2f}° (given {self.given_deg:.1f}°), tracked with it from "
                f"{self.since_s:.1f} s on (the given angle before)"
            )
        if self.estimated and abs(self.angle_deg - self.given_deg) > max(0.5, 3 * self.std_deg):
            return (
                f"angle between the joint axes estimated from the motion: {self.angle_deg:.2f}° "
                f"± {self.std_deg:.2f}° (given {self.given_deg:.1f}°); tracked with the estimate"
            )
        return ""


def given_angle(joint: TwoAxisJoint, reason: str = "") -> AxesAngle:
    """The given angle, not estimated (``reason`` why, '' when the user chose so)."""
    deg = math.degrees(math.acos(joint.c0))
    return AxesAngle(angle_deg=deg, given_deg=deg, reason=reason)


Piece = tuple[AngleSums, FloatArray]  # a joint segment's summed windows and a δ track on them


def profile_cost(
    sums: WindowSums,
    lin: FloatArray,
    scale: float,
    params: HeadingParams,
    passes: int = PROFILE_PASSES,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``Φ`` (module docstring) of ``sums`` window by window, its data part ``½ info·J_k`` and
    the δ track, arrays ``(M,)`` (``Φ`` is the sum of the first).

    The track: ``passes`` Gauss-Newton passes on the whole track from ``lin`` (each
    window linearised there, filtered and smoothed from ``lin[0]``, as
    :func:`~magfree.stages.heading_two_axis.smoothed_track` re-linearises). Each window's
    share of the prior is its step from the window before (the first: from ``lin[0]``).
    """
    xs = lin
    for _ in range(passes):
        y, info = h2.solve_windows(sums, xs, scale)
        x, P = hf.kalman_filter(y, info, params, float(lin[0]), INITIAL_VARIANCE)
        xs = hf.rts_smoother(x, P, params)[0]
    data = 0.5 * scale * TwoAxisJoint.cost(sums, xs)
    step = np.diff(xs, prepend=xs[0])
    prior = 0.5 * step * step / params.q
    prior[0] = 0.5 * (xs[0] - lin[0]) ** 2 / INITIAL_VARIANCE
    return data + prior, data, xs


def joint_fit(
    pieces: list[Piece],
    theta: float,
    bounds: tuple[float, float],
    scale: float,
    params: HeadingParams,
) -> tuple[float, float, list[float], list[FloatArray]]:
    """The minimum of ``Φ`` over the angle and the δ tracks of ``pieces`` together, from
    ``theta`` within ``bounds`` (rad): the angle, its standard deviation (deg; inf without
    information), the minima of the ``PARTS`` quarters of the windows (rad), and the tracks.

    Gauss-Newton on ``(δ_1..δ_M, c)`` with ``c = cos θ``: per window the residuals
    ``r = Re(e^{iδ} w) + p − c`` have ``∂r/∂δ = −Im(e^{iδ} w)`` and ``∂r/∂c = −1``, so the
    window sums (:class:`AngleSums`) give every block of the normal equations; the δ block
    is the random walk's tridiagonal plus the windows' curvature, solved banded, and ``c``
    by its Schur complement ``σ = h_cc − bᵀ K⁻¹ b`` (``1/σ``: the variance of ``c``). A
    quarter's minimum: its windows' share of the gradient and curvature in ``c`` along the
    tracks' sensitivity ``dδ/dc = −K⁻¹ b``.
    """
    c_lo, c_hi = math.cos(bounds[1]), math.cos(bounds[0])
    c = math.cos(theta)
    tracks = [lin.copy() for _, lin in pieces]
    sigma = 0.0
    sens: list[FloatArray] = []
    for _ in range(MAX_ITERATIONS):
        gc = hc = 0.0
        bu = bv = 0.0
        parts = []
        for (sums, lin), x in zip(pieces, tracks, strict=True):
            K, gd, b, g_c, h_c = _normal_equations(sums, x, lin[0], c, scale, params)
            u, v = solveh_banded(K, np.column_stack((gd, b))).T
            gc += g_c
            hc += h_c
            bu += float(b @ u)
            bv += float(b @ v)
            parts.append((u, v))
        sigma = hc - bv
        if not sigma > 0:
            return math.acos(c), math.inf, [], tracks
        dc = -(gc - bu) / sigma
        dc = min(c_hi, max(c_lo, c + dc)) - c
        sens = []
        for i, (u, v) in enumerate(parts):
            tracks[i] = tracks[i] + np.clip(-u - v * dc, -h2.MAX_STEP, h2.MAX_STEP)
            sens.append(-v)
        c += dc
        if abs(dc) < math.sin(math.acos(c)) * math.radians(TOLERANCE_DEG):
            break
    theta = math.acos(c)
    s = math.sin(theta)
    # the std for residuals of the nominal constraint noise, scaled up when they are larger
    data = 0.0
    for (sm, _), x in zip(pieces, tracks, strict=True):
        data += 0.5 * scale * float(TwoAxisJoint.cost(sm.at(c), x).sum())
    samples = sum(float(sm.Uo.sum()) for sm, _ in pieces)
    spread = max(1.0, math.sqrt(2.0 * data / samples)) if samples else 1.0
    std = math.degrees(spread / math.sqrt(sigma) / s)
    # each window's gradient and curvature in c along the tracks' sensitivity
    G, C = [], []
    for (sums, _), x, v in zip(pieces, tracks, sens, strict=True):
        g_d, H = TwoAxisJoint.gradient_curvature(sums.at(c), x)
        e = np.exp(1j * x)
        tw = e * sums.Tw
        b = scale * tw.imag
        g_c = -scale * (tw.real + sums.Up - c * sums.Uo)
        G.append(g_c + scale * g_d * v)
        C.append(scale * sums.Uo + 2.0 * v * b + scale * H * v * v)
    G_all, C_all = np.concatenate(G), np.concatenate(C)
    quarters = []
    for part in np.array_split(np.arange(len(G_all)), PARTS):
        cq = float(C_all[part].sum())
        if cq > 0:
            c_q = c - float(G_all[part].sum()) / cq
            quarters.append(math.acos(min(1.0, max(-1.0, c_q))))
    return theta, std, quarters, tracks


def _normal_equations(
    sums: AngleSums, x: FloatArray, anchor: float, c: float, scale: float, params: HeadingParams
) -> tuple[FloatArray, FloatArray, FloatArray, float, float]:
    """The Gauss-Newton normal equations of one piece at the track ``x`` and ``c``: the δ block
    ``K`` in upper banded form ``(2, M)``, the δ gradient ``(M,)``, the δ–c coupling ``b``
    ``(M,)``, the c gradient and curvature (see :func:`joint_fit`)."""
    g_d, H = TwoAxisJoint.gradient_curvature(sums.at(c), x)
    tw = np.exp(1j * x) * sums.Tw
    step = np.diff(x)
    q = params.q
    grad = scale * g_d
    grad[0] += (x[0] - anchor) / INITIAL_VARIANCE
    grad[1:] += step / q
    grad[:-1] -= step / q
    diag = scale * H + 2.0 / q
    diag[0] += 1.0 / INITIAL_VARIANCE - 1.0 / q
    diag[-1] -= 1.0 / q
    K = np.empty((2, len(x)))
    K[0, 0] = 0.0
    K[0, 1:] = -1.0 / q
    K[1] = diag
    b = scale * tw.imag
    g_c = -scale * float((tw.real + sums.Up - c * sums.Uo).sum())
    h_c = scale * float(sums.Uo.sum())
    return K, grad, b, g_c, h_c


def estimate_axes_angle(
    joint: TwoAxisJoint,
    segments: list[h2.MeasuredSegment],
    params: HeadingParams,
    max_std_deg: float,
    max_change_deg: float,
) -> AxesAngle:
    """The angle between the axes from the motion of the joint segments ``segments``.

    Parameters
    ----------
    joint : TwoAxisJoint
        The given joint (its ``c0`` is the given angle).
    segments : list of MeasuredSegment
        The joint segments (:func:`magfree.stages.heading_two_axis.measure_segment` with
        ``joint``); those whose heading start is ambiguous are left out.
    params : HeadingParams
    max_std_deg, max_change_deg : float
        The estimate is used when its standard deviation is at most ``max_std_deg`` and it
        is within ``max_change_deg`` of the given angle (deg).

    Returns
    -------
    AxesAngle
    """
    scale = h2.information_scale(joint, params)
    coarse = grouped_params(params)
    g = round(coarse.dt_block / params.dt_block)
    pieces = []
    for seg in segments:
        if seg.start is None or seg.start.ambiguous or len(seg.sums) < 2 * g:
            continue
        sums = seg.sums.grouped(g)
        # the causal filter's track at the given angle starts the Gauss-Newton iterations
        start = seg.start.delta
        track = h2.filter_windows(sums.at(joint.c0), scale, coarse, start, INITIAL_VARIANCE)[0]
        pieces.append((sums, track))
    if not pieces:
        return given_angle(joint, "no stretch of motion whose heading could be found")
    return angle_from_pieces(joint, pieces, scale, coarse, max_std_deg, max_change_deg)[0]


def grouped_params(params: HeadingParams) -> HeadingParams:
    """The heading parameters of windows summed to ``GROUP_SECONDS`` (the random walk of a
    group)."""
    g = max(1, round(GROUP_SECONDS / params.dt_block))
    return replace(params, q=params.q * g, dt_block=params.dt_block * g)


def angle_from_pieces(
    joint: TwoAxisJoint,
    pieces: list[Piece],
    scale: float,
    coarse: HeadingParams,
    max_std_deg: float,
    max_change_deg: float,
    start: float | None = None,
    bias_deg: float = 0.0,
) -> tuple[AxesAngle, list[FloatArray]]:
    """:func:`estimate_axes_angle` of grouped window sums and δ tracks at the given angle
    (``coarse``: :func:`grouped_params`); also the δ tracks at the estimate (per group, rad).
    ``start``: the angle the Gauss-Newton iterations start from (rad; default the given).
    ``bias_deg``: a bias of the estimate its std does not cover (deg; the causal estimate's,
    ``two_axis_angle_online.CAUSAL_BIAS_DEG``): an estimate within ``AGREE_STD`` std plus
    this of the given angle keeps the given one."""
    theta0 = math.acos(joint.c0)
    span = math.radians(MAX_SEARCH_DEG)
    lo, hi = max(theta0 - span, 0.01), min(theta0 + span, math.pi - 0.01)
    first = theta0 if start is None or not lo <= start <= hi else start
    theta, std, fits, tracks = joint_fit(pieces, first, (lo, hi), scale, coarse)
    # the quarters of the motion: their scatter shows what the constraint's own residuals do
    # not (a model error that depends on the poses)
    scatter = 0.0
    if len(fits) > 1:
        scatter = math.degrees(float(np.std(fits, ddof=1))) / math.sqrt(len(fits))
    formal, std = std, math.hypot(std, scatter)
    est, given = math.degrees(theta), math.degrees(theta0)
    out = {"given_deg": given, "estimate_deg": est, "std_deg": std}
    off = est - given
    # at the search's edge: joint_fit clamps cos θ to the bound's cosine, and acos of it is
    # the bound to rounding only (not bit-equal for edges below ~55° or above ~150°)
    edge = min(abs(theta - lo), abs(theta - hi)) < EDGE_TOLERANCE
    # the given angle contradicted: the estimate at the search's edge (MAX_SEARCH_DEG from
    # it) and either far beyond its std or every quarter beyond max_change on the same side
    side = [math.degrees(f) - given for f in fits]
    quarters_far = len(side) > 1 and all(x * off > 0 and abs(x) > max_change_deg for x in side)
    if edge and (abs(off) > CONTRADICT_STD * std or quarters_far):
        at = "at least "
        reason = (
            f"the motion contradicts it: the angle between the axes fits {at}{abs(off):.0f}° "
            f"{'more' if off > 0 else 'less'} (estimate {est:.1f}° ± {std:.1f}°"
            + (
                f", the {len(fits)} parts of the recording {math.degrees(min(fits)):.0f}° to "
                f"{math.degrees(max(fits)):.0f}°"
                if quarters_far
                else ""
            )
            + "): axis1/axis2 (or the zero pose) do not fit this joint, and the heading read "
            "from them would be wrong by about as much (a hinge: track it with dof=1; "
            "axes right but their angle not: give it, Settings.axes_angle_deg)"
        )
        return AxesAngle(angle_deg=given, reason=reason, contradicted=True, **out), tracks
    if not std <= max_std_deg:
        if scatter > formal:
            why = (
                f"the {len(fits)} parts of the recording give {math.degrees(min(fits)):.1f}° to "
                f"{math.degrees(max(fits)):.1f}°: the joint does not fit a fixed angle (axes "
                "off the real ones?)"
            )
        else:
            why = "the axes need to tilt in varied ways for it"
        reason = (
            f"the motion does not identify the angle: estimate {est:.1f}° ± {std:.1f}°, more "
            f"than the {max_std_deg:g}° accepted; {why}"
        )
        return AxesAngle(angle_deg=given, reason=reason, **out), tracks
    if abs(est - given) > max_change_deg or edge:
        reason = (
            f"the estimate from the motion, {est:.1f}° ± {std:.2f}°, is more than "
            f"{max_change_deg:g}° from it: check the axes"
        )
        return AxesAngle(angle_deg=given, reason=reason, **out), tracks
    if abs(est - given) <= AGREE_STD * std + bias_deg:  # the motion does not contradict it
        return AxesAngle(angle_deg=given, **out), tracks
    return AxesAngle(angle_deg=est, estimated=True, **out), tracks
