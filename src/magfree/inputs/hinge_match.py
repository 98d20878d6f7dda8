"""Do the two sensors move like the two sides of a hinge with the given axes?

Files out of sync by a lag that the data show are caught by :mod:`magfree.inputs.pairing`;
files that were never recorded together (two recordings of the same robot, a file from
another session, files out of sync beyond the lag sought) show no lag: the hinge's gyroscope
constraint ``‖ω1 × j1‖ = ‖ω2 × j2‖`` (Seel et al. 2012) fits at none. The pairing's scalar
(the norms, then a 0.5 s moving average) cannot tell such pairs from soft tissue that shakes
the sensors: the norm rectifies the wobble, so its mismatch ``D`` is 0.26–0.47 on simulated
soft tissue (wobble 0.03 rad), 0.91–1.0 with twice the wobble, and 0.66–0.90 on the
unsynchronised OpenAXES pairs.

Here the vectors ``ω_k × j_k`` are averaged over 0.5 s *before* their norms are taken: the
wobble, an oscillation of the sensor on its segment, averages out as a vector, the segment's
motion does not (``ω × j`` is linear in ``ω``, and a hinge's two vectors differ only by the
rotation about the axis, slow against 0.5 s). Then, as in the pairing check, the scalars are
demeaned, smoothed over 0.5 s and compared at zero lag, each scaled to unit energy (a gyroscope
in other units, warned about by the unit check, is no reason here):
``D = ½ Σ (s1/‖s1‖ − s2/‖s2‖)² = 1 − corr(s1, s2)`` (0: the constraint holds, about 1: no
relation, up to 2: opposite).

Wrong axes on a real hinge make ``D`` high too (axis1's vector given for both: 1.0–1.04), and
those are the business of the constraint's residual ("the given hinge axes do not fit the
motion", a warning). So a high ``D`` is refused only when no other axes make the pair a hinge
either: ``D`` is then computed for 64 directions per sensor (a hemisphere, about 15° apart;
``‖mean(ω) × j‖`` for all of them from one product of the 0.5-s means with the directions)
and the smallest of the 64 × 64 pairs taken (on at most 5 min of the recording).

Measured (``benchmarks/rate_check.py``; axes given, ``D`` at zero lag / the best over any
axes): DIODEM trial1 rigid and soft tissue, the three hinge pairs with their nominal axes
0.01–0.03; the OpenAXES circles with (z, z) 0.00; simulated hinges (default, soft tissue with
0.03 and 0.06 rad wobble, robot-like; 40/100/1000 Hz; 15 s; three seeds) 0.00–0.17; axis1
given for both 1.00–1.04 / 0.00–0.02. Not a hinge pair: OpenAXES circle-200 0.93 / 0.62, the
radius of one circle with the carpus of another 0.78–0.86 / 0.58–0.86, two simulated
recordings 0.56–1.49 / 0.26–0.89; a simulated two-axis joint tracked as a hinge 1.16 / 0.49.
Refused: ``D ≥ 0.4`` with the given axes and ``≥ 0.3`` with any, when both sensors turn off
their axes at all (the scalars' RMS at least 0.02 rad/s: with segment 1 still and segment 2
turning about the axis both are noise), and when both keep at least 0.4 of their RMS through
the 0.5-s means (``steady``: 0.91–1.0 on the pairs above that are no hinge, 0.49–1.0 on the
hinges; 0.10–0.23 where segment 1 hardly moves and soft tissue shakes both sensors — a seated
knee extension — whose ``D`` reaches 0.4–1.07: noise, not evidence) — all of the above but one
pair of simulated robot-like recordings (0.26 with other axes). Held values (a row repeating
the one before exactly: a stream's frozen run) are left out like dropouts.

A constant gyroscope bias adds ``b × j`` to each vector, which on slow motion (robot-like,
0.05 rad/s RMS) is as large as the motion: a real hinge whose uncalibrated gyroscopes are off by
about 3 °/s (0.03 rad/s per component) gave ``D`` 0.66–0.80 and 0.42–0.54 with any axes, and was
refused (2 of 20 simulated robot-like seeds; 0.05 rad/s per component: also 2 of 20). So before
a refusal each gyroscope's bias off its axis is fitted to the constraint (least squares, at most
0.1 rad/s per component): the pair is cleared if that leaves ``D < 0.1`` (those hinges: 0.000–
0.001; 40 pairs of two simulated recordings, robot-like and default: 0.23–1.49, none cleared).
The lag check of :mod:`magfree.inputs.pairing` asks the same (:func:`fits_with_bias`) before it
says "runs … late", and also that zero lag then fits at least twice as well as the lag found
(with its own biases fitted): fitted biases make files 0.2–0.5 s out of sync fit at zero lag
as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d
from scipy.optimize import least_squares

FloatArray = NDArray[np.float64]

VECTOR_SMOOTH = 0.5  # s: moving average of ω × j before the norm
SCALAR_SMOOTH = 0.5  # s: moving average of the norms (as the pairing check's)
MISMATCH_REFUSE = 0.4  # D at zero lag at or above which the pair is refused
ANY_AXES_REFUSE = 0.3  # ... and the best D over any axes at or above this
GRID_DIRECTIONS = 64  # directions per sensor tried for "any axes" ...
GRID_MAX_S = 300.0  # ... on at most this much of the recording (s)
MIN_RMS = 0.02  # rad/s: both scalars must vary at least this much to judge ...
MIN_STEADY = 0.4  # ... and keep at least this share of their RMS through the 0.5-s means
MIN_S = 10.0  # s: shorter recordings are not judged
BLOCK_RATE = 20.0  # Hz: the gyroscope is averaged into blocks of about this rate first
MAX_BIAS = 0.1  # rad/s: the constant gyroscope bias (per component off the axis) fitted before
# a refusal (an uncalibrated MEMS gyroscope's 1-3 °/s made slow real hinges look like no hinge)
DEBIASED_CLEAR = 0.1  # ... which clears the pair when it leaves D below this (biased simulated
# hinges 0.000-0.001, pairs of two recordings 0.23-1.49)


@dataclass(frozen=True)
class HingeMatch:
    """What :func:`hinge_match` found.

    Attributes
    ----------
    mismatch : float
        ``D`` at zero lag with the given axes (module docstring).
    rms : tuple of two floats
        rad/s, the RMS of each sensor's (demeaned, smoothed) scalar ``‖ω_k × j_k‖``.
    steady : tuple of two floats
        The RMS of each smoothed scalar against the RMS of the raw ``‖ω_k × j_k‖`` (demeaned):
        near 1 where the segment's motion makes it, small where wobble or noise does (then the
        pair is not judged); computed, like ``best``, only when ``D ≥ 0.4`` (else 1).
    best : float
        The smallest ``D`` over any axes (a grid of 64 directions per sensor, and the given
        ones); computed only when the given axes leave ``D ≥ 0.4`` (else equal to
        ``mismatch``).
    debiased : float
        ``D`` with the given axes after a constant bias of each gyroscope (at most 0.1 rad/s
        per component off its axis) is fitted to the constraint; computed only when the
        others would refuse the pair (else equal to ``mismatch``); below 0.1 it clears the
        pair (a hinge seen through uncalibrated gyroscopes).
    """

    mismatch: float
    rms: tuple[float, float]
    best: float
    steady: tuple[float, float] = (1.0, 1.0)
    debiased: float = math.nan

    @property
    def not_a_hinge(self) -> bool:
        """Whether the pair plainly does not move like the two sides of any hinge."""
        return (
            self.mismatch >= MISMATCH_REFUSE
            and self.best >= ANY_AXES_REFUSE
            and min(self.rms) >= MIN_RMS
            and min(self.steady) >= MIN_STEADY
            and not self.debiased < DEBIASED_CLEAR
        )


def _smoothed(gyr: FloatArray, rate: float) -> tuple[FloatArray, NDArray[np.bool_], float]:
    """The 0.5-s means ``(M, 3)`` of ``gyr`` ``(N, 3)`` on blocks of about 0.05 s (NaN and held
    values left out), where they hold samples ``(M,)``, and the blocks' rate (Hz).

    ``mean(ω) × j = mean(ω × j)``: one mean serves every axis."""
    m = max(1, int(rate // BLOCK_RATE))
    n = len(gyr) // m * m
    g = gyr[:n].reshape(-1, m, 3)
    held = np.zeros(n, dtype=bool)  # a row repeating the one before exactly: a held value
    held[1:] = (gyr[1:n] == gyr[: n - 1]).all(axis=1)  # (a stream's frozen run), no sample
    ok = np.isfinite(g.sum(axis=2)) & ~held.reshape(-1, m)  # (M, m)
    count = ok.sum(axis=1).astype(np.float64)
    w = np.where(ok[..., None], g, 0.0).sum(axis=1)  # (M, 3) sums of the finite samples
    r = rate / m
    width = max(1, round(VECTOR_SMOOTH * r))
    weight = uniform_filter1d(count, width, mode="nearest")
    mean = uniform_filter1d(w, width, axis=0, mode="nearest")
    have = weight > 0.5 * m
    mean = np.divide(mean, weight[:, None], out=np.zeros_like(mean), where=have[:, None])
    return mean, have, r


def _scalars(mean: FloatArray, have: NDArray[np.bool_], axes: FloatArray, r: float) -> FloatArray:
    """``(K, M)`` the demeaned, smoothed ``‖mean(ω) × j‖`` for the unit ``axes`` ``(K, 3)``
    (0 where a window holds no sample)."""
    along = mean @ axes.T  # (M, K)
    s = np.sqrt(np.maximum(np.einsum("ij,ij->i", mean, mean)[:, None] - along**2, 0.0))
    s = np.where(have[:, None], s, 0.0)
    width = max(1, round(SCALAR_SMOOTH * r))
    s = uniform_filter1d(s, width, axis=0, mode="nearest")
    ok = uniform_filter1d(have.astype(np.float64), width, mode="nearest") > 0.5
    if not ok.any():
        return np.zeros((len(axes), len(mean)))
    s = (s - s[ok].mean(axis=0)) * ok[:, None]
    return s.T


def _directions(n: int) -> FloatArray:
    """``(n, 3)`` unit vectors spread evenly over a hemisphere (a Fibonacci lattice; the sign of
    an axis does not change ``‖ω × j‖``): about 15° apart for 64."""
    k = np.arange(n) + 0.5
    z = k / n
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    r = np.sqrt(1.0 - z * z)
    return np.column_stack((r * np.cos(phi), r * np.sin(phi), z))


def _mismatch(x: FloatArray, y: FloatArray) -> FloatArray:
    """``D`` ``(K1, K2)`` between the rows of ``x`` ``(K1, M)`` and ``y`` ``(K2, M)``: ``1 −``
    their correlation (each scaled to unit energy; NaN for a row without any)."""
    nx = np.sqrt(np.einsum("ij,ij->i", x, x))
    ny = np.sqrt(np.einsum("ij,ij->i", y, y))
    with np.errstate(invalid="ignore", divide="ignore"):
        return 1.0 - (x / nx[:, None]) @ (y / ny[:, None]).T


def hinge_match(
    gyr1: FloatArray, gyr2: FloatArray, axis1: FloatArray, axis2: FloatArray, rate: float
) -> HingeMatch | None:
    """``D`` with the given unit hinge axes ``axis1`` (S1), ``axis2`` (S2), the scalars' RMS
    and, if ``D`` is high, the smallest ``D`` over any axes, of two gyroscopes ``(N, 3)``
    (rad/s, NaN for dropouts) at ``rate`` Hz; None for recordings under 10 s or without usable
    samples."""
    if len(gyr1) < MIN_S * rate:
        return None
    m1, h1, r = _smoothed(np.asarray(gyr1, dtype=np.float64), rate)
    m2, h2, _ = _smoothed(np.asarray(gyr2, dtype=np.float64), rate)
    x = _scalars(m1, h1, np.reshape(axis1, (1, 3)), r)
    y = _scalars(m2, h2, np.reshape(axis2, (1, 3)), r)
    both = (x[0] != 0.0) & (y[0] != 0.0)
    if int(both.sum()) < MIN_S * r / 2:
        return None
    x, y = x[:, both], y[:, both]
    d = float(_mismatch(x, y)[0, 0])
    if not np.isfinite(d):
        return None
    rms = (float(np.sqrt(x[0] @ x[0] / x.shape[1])), float(np.sqrt(y[0] @ y[0] / y.shape[1])))
    best, steady = d, (1.0, 1.0)
    if d >= MISMATCH_REFUSE:  # would any other axes make it a hinge? (then: wrong axes)
        steady = (rms[0] / _raw_rms(gyr1, axis1), rms[1] / _raw_rms(gyr2, axis2))
        grid = _directions(GRID_DIRECTIONS)
        keep = np.flatnonzero(both)[: round(GRID_MAX_S * r)]  # the first 5 min suffice
        xs = _scalars(m1[keep], h1[keep], grid, r)
        ys = _scalars(m2[keep], h2[keep], grid, r)
        best = min(d, float(np.nanmin(_mismatch(xs, ys), initial=np.inf)))
    found = HingeMatch(d, rms, best, steady, d)
    if found.not_a_hinge:  # a constant gyroscope bias distorts slow motion's ‖ω × j‖
        found = HingeMatch(d, rms, best, steady, _debiased(m1, h1, m2, h2, axis1, axis2, r))
    return found


def _debiased(m1: FloatArray, h1: NDArray[np.bool_], m2: FloatArray, h2: NDArray[np.bool_],
              axis1: FloatArray, axis2: FloatArray, r: float) -> float:  # fmt: skip
    """``D`` at zero lag of the 0.5-s means ``(M, 3)`` (held where ``h``) with each
    gyroscope's constant bias off its axis fitted (:func:`_fit_bias`, on the first 5 min: 0.1 s;
    on a whole hour 2.8 s)."""
    x = _scalars(m1, h1, np.reshape(axis1, (1, 3)), r)
    y = _scalars(m2, h2, np.reshape(axis2, (1, 3)), r)
    both = (x[0] != 0.0) & (y[0] != 0.0)
    if int(both.sum()) < MIN_S * r / 2:
        return math.nan
    keep = np.flatnonzero(both)[: round(GRID_MAX_S * r)]  # a constant: 5 min suffice
    b1, b2 = _fit_bias(m1[keep], m2[keep], axis1, axis2)
    x = _scalars(m1 - b1, h1, np.reshape(axis1, (1, 3)), r)[:, both]
    y = _scalars(m2 - b2, h2, np.reshape(axis2, (1, 3)), r)[:, both]
    return float(_mismatch(x, y)[0, 0])


def fits_with_bias(
    gyr1: FloatArray,
    gyr2: FloatArray,
    axis1: FloatArray,
    axis2: FloatArray,
    rate: float,
    lag_s: float = 0.0,
) -> bool:
    """Whether the two gyroscopes ``(N, 3)`` (rad/s, NaN for dropouts) at ``rate`` Hz fit the
    hinge with the unit axes at zero lag once each one's constant bias is fitted (``D < 0.1``)
    and, for a lag ``lag_s`` (s) that fits better without the fit, at least twice as well there
    as at that lag with its own biases fitted: a synchronised hinge whose uncalibrated
    gyroscopes make another lag look better (a simulated robot-like hinge, 3 °/s per
    component: "runs 7.13 s late" before), not files out of sync by a short lag (0.2–0.5 s:
    the bias fit makes them fit at zero lag too, D < 0.1)."""
    if len(gyr1) < MIN_S * rate:
        return False
    m1, h1, r = _smoothed(np.asarray(gyr1, dtype=np.float64), rate)
    m2, h2, _ = _smoothed(np.asarray(gyr2, dtype=np.float64), rate)
    zero = _debiased(m1, h1, m2, h2, axis1, axis2, r)
    if not zero < DEBIASED_CLEAR:
        return False
    k = round(abs(lag_s) * r)
    if k == 0 or k >= len(m1) // 2:
        return True
    at_lag = min(  # either direction (the sign convention of the lag is the caller's)
        _debiased(m1[k:], h1[k:], m2[:-k], h2[:-k], axis1, axis2, r),
        _debiased(m1[:-k], h1[:-k], m2[k:], h2[k:], axis1, axis2, r),
    )
    return bool(not zero * 2.0 > at_lag)


def _fit_bias(
    m1: FloatArray, m2: FloatArray, axis1: FloatArray, axis2: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The constant biases ``(3,)`` (rad/s, off each axis, each component within ±MAX_BIAS)
    of the gyroscopes' 0.5-s means ``(M, 3)`` that fit ``‖(m1 − b1) × j1‖ = ‖(m2 − b2) × j2‖``
    best in least squares."""

    def basis(j: FloatArray) -> FloatArray:  # (2, 3): two unit vectors perpendicular to j
        u = np.linalg.svd(np.reshape(j, (1, 3)))[2]
        return u[1:]

    e1, e2 = basis(axis1), basis(axis2)
    c1, c2 = m1 @ e1.T, m2 @ e2.T  # (M, 2): the parts off the axes, whose norms are ‖m × j‖

    def residual(p: FloatArray) -> FloatArray:
        return np.hypot(*(c1 - p[:2]).T) - np.hypot(*(c2 - p[2:]).T)

    p = least_squares(residual, np.zeros(4), bounds=(-MAX_BIAS, MAX_BIAS)).x
    return p[:2] @ e1, p[2:] @ e2


def perp_norm(gyr: FloatArray, axis: FloatArray) -> FloatArray:
    """``(N,)`` ``‖ω × j‖`` of ``gyr`` ``(N, 3)`` and the unit ``axis`` ``(3,)`` (the hinge's
    gyroscope constraint's two sides; also :mod:`magfree.inputs.pairing`'s)."""
    c = np.cross(np.asarray(gyr, dtype=np.float64), axis)
    return np.sqrt(np.einsum("ij,ij->i", c, c))


def _raw_rms(gyr: FloatArray, axis: FloatArray) -> float:
    """rad/s, the RMS of the demeaned ``‖ω × j‖`` of ``gyr`` ``(N, 3)`` sample by sample (NaN
    rows left out); inf without samples."""
    s = perp_norm(gyr, axis)
    s = s[np.isfinite(s)]
    if s.size < 2:
        return math.inf
    s = s - s.mean()
    return float(np.sqrt(s @ s / s.size)) or math.inf


def hinge_message(match: HingeMatch, names: tuple[str, str]) -> str:
    """The one-line refusal for a pair that does not move like the two sides of any hinge."""
    return (
        f"{names[0]} and {names[1]} do not move like the two sides of a hinge: "
        f"|ω1 × axis1| and |ω2 × axis2| must agree at every instant, and with the given axes "
        f"they disagree (mismatch {100 * match.mismatch:.0f} %; a hinge gives under 20 %) at zero "
        f"lag and at every lag sought, with any other axes too (at best {100 * match.best:.0f} "
        "%): files not recorded together (another session, out of sync by more than 30 s), "
        "sensors not on the two segments of one hinge joint, or a joint with more freedom (a "
        "two-axis joint: dof=2, --dof 2)"
    )
