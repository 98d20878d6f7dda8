"""The comparisons behind :mod:`magfree.evaluation.sync`: gyroscope against truth, any lag.

Two ways to compare, the denser series being the one interpolated: the truth slerped to each
IMU sample interval shifted by the lag, or (a truth sparser than the IMU samples) the gyroscope's
mean over each truth interval shifted back by it. Plus the correlation statistics and the peak.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from .. import quat

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

RATE_MARGIN = 1.5  # truth rates beyond this × the largest gyroscope rate are glitches
SPARSER = 1.2  # a truth whose interval is this many IMU intervals or more: compare on its own


class Comparison:
    """Gyroscope against truth over one set of intervals, for any lag.

    ``prepare(lag)`` sets a provisional lag (used by the relative comparison for the rotation of
    sensor 1's gyroscope), ``defined(lo, hi)`` says which intervals take part at every lag in
    ``[lo, hi]``, ``rates(lag, idx)`` gives the measured and the truth's rates ``(k, 3)`` (rad/s)
    over the intervals ``idx``.
    """

    n: int

    def prepare(self, lag: float) -> None:  # pragma: no cover - default: nothing to prepare
        pass

    def defined(self, lo: float, hi: float) -> BoolArray:
        raise NotImplementedError

    def rates(self, lag: float, idx: NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError


def _interval_times(t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Start and end of each IMU sample's interval ``(t[k-1], t[k]]`` (the first: one interval)."""
    dt = np.diff(t)
    first = np.median(dt) if dt.size else 1.0
    return np.concatenate(([t[0] - first], t[:-1])), t


def _covered(
    knots: FloatArray, bad: BoolArray, lo: FloatArray, hi: FloatArray, ends: bool
) -> BoolArray:
    """Whether ``[lo, hi]`` lies within the knots' span and touches no bad item.

    ``ends=True``: the items are the knots themselves (truth samples, slerped between), else the
    intervals ``(knots[k], knots[k+1]]`` (gyroscope samples).
    """
    cum = np.concatenate(([0], np.cumsum(bad)))
    i0 = np.searchsorted(knots, lo, side="right") - 1
    i1 = np.searchsorted(knots, hi, side="left")
    inside = (i0 >= 0) & (i1 <= len(knots) - 1)
    i0 = np.clip(i0, 0, len(knots) - 1)
    i1 = np.clip(i1, 0, len(knots) - 1)
    if ends:
        return inside & (cum[i1 + 1] - cum[i0] == 0)
    return inside & (i1 > i0) & (cum[i1] - cum[i0] == 0)


def _limit(*gyr: FloatArray) -> float:
    """The fastest plausible truth rate for these gyroscopes, rad/s."""
    return RATE_MARGIN * sum(float(np.nanmax(np.linalg.norm(g, axis=1))) for g in gyr) + 0.1


def _rotation_rate(q0: FloatArray, q1: FloatArray, dt: FloatArray) -> FloatArray:
    """Mean rate (frame of ``q0``'s body, rad/s) that turns ``q0`` into ``q1`` in ``dt`` s."""
    return quat.to_rotvec(quat.multiply(quat.conj(q0), q1)) / dt[:, None]


class OnImuIntervals(Comparison):
    """The truth slerped to each IMU sample interval shifted by the lag (a truth at least as
    dense as the IMU samples: interpolating it costs less than interpolating the gyroscope)."""

    def __init__(self, t, t_src, q_src, gyr, gyr_s1=None):
        self.t0, self.t1 = _interval_times(t)
        self.n = len(t)
        self.t_src, self.q_src = t_src, q_src
        self.gyr, self.gyr_s1 = gyr, gyr_s1
        ok = np.isfinite(gyr).all(1)
        if gyr_s1 is not None:
            ok &= np.isfinite(gyr_s1).all(1)
        self.gyr_ok = ok
        self.bad_truth = ~np.isfinite(q_src).all(1)

    def defined(self, lo, hi):
        return self.gyr_ok & _covered(
            self.t_src, self.bad_truth, self.t0 + lo, self.t1 + hi, ends=True
        )

    def rates(self, lag, idx):
        q0 = quat.resample(self.t_src, self.q_src, self.t0[idx] + lag)
        q1 = quat.resample(self.t_src, self.q_src, self.t1[idx] + lag)
        w = _rotation_rate(q0, q1, self.t1[idx] - self.t0[idx])
        if self.gyr_s1 is None:
            return self.gyr[idx], w
        mid = quat.slerp(q0, q1, 0.5)  # q_S1_S2 at the interval's middle
        return self.gyr[idx] - quat.rotate(quat.conj(mid), self.gyr_s1[idx]), w


class OnTruthIntervals(Comparison):
    """The gyroscope averaged over each truth sample interval shifted back by the lag (a truth
    sparser than the IMU samples, e.g. 30 Hz optical against 100 Hz: the truth's own rotation
    between its samples is exact, the dense gyroscope is the one interpolated). The average is
    that of its integral ``G``, piecewise linear between the IMU samples."""

    def __init__(self, t, t_src, q_src, gyr, gyr_s1=None):
        t0, t1 = _interval_times(t)
        self.t, self.t0, self.t1 = t, t0, t1
        self.knots = np.concatenate(([t0[0]], t1))
        self.a, self.b = t_src[:-1], t_src[1:]
        self.n = len(t_src) - 1
        self.t_src, self.q_src = t_src, q_src
        self.gyr, self.gyr_s1 = gyr, gyr_s1
        self.truth = _rotation_rate(q_src[:-1], q_src[1:], self.b - self.a)
        self.truth_ok = np.isfinite(self.truth).all(1)
        self.prepare(0.0)

    def prepare(self, lag):
        if self.gyr_s1 is None:
            m = self.gyr
        else:  # relative rate in S2 with q_S1_S2 at the provisional lag
            q = quat.resample(self.t_src, self.q_src, 0.5 * (self.t0 + self.t1) + lag)
            m = self.gyr - quat.rotate(quat.conj(q), self.gyr_s1)
        self.bad = ~np.isfinite(m).all(1)
        step = np.where(self.bad[:, None], 0.0, m) * (self.t1 - self.t0)[:, None]
        G = np.concatenate((np.zeros((1, 3)), np.cumsum(step, axis=0)))
        self.G = CubicSpline(self.knots, G, axis=0)

    def defined(self, lo, hi):
        return self.truth_ok & _covered(self.knots, self.bad, self.a - hi, self.b - lo, ends=False)

    def rates(self, lag, idx):
        a, b = self.a[idx] - lag, self.b[idx] - lag
        return (self.G(b) - self.G(a)) / (b - a)[:, None], self.truth[idx]


def make_comparison(t, t_src, q_src, gyr, gyr_s1=None) -> Comparison:
    """The comparison that interpolates the denser of the two series.

    Truth samples between which the truth turns faster than the gyroscopes ever do (a marker
    swap, a jump) are glitches and count as missing, like an occlusion.
    """
    limit = _limit(gyr) if gyr_s1 is None else _limit(gyr, gyr_s1)
    w = np.linalg.norm(_rotation_rate(q_src[:-1], q_src[1:], np.diff(t_src)), axis=1)
    glitch = np.flatnonzero(w > limit)
    if glitch.size:
        q_src = q_src.copy()
        q_src[glitch] = np.nan
        q_src[glitch + 1] = np.nan
    sparse = np.median(np.diff(t_src)) > SPARSER * np.median(np.diff(t))
    kind = OnTruthIntervals if sparse else OnImuIntervals
    return kind(t, t_src, q_src, gyr, gyr_s1)


def _stats(x: FloatArray, y: FloatArray, parts: Sequence[NDArray[np.intp]]) -> FloatArray:
    """Sufficient statistics ``(P, 5, 3)`` (Σx, Σy, Σxy, Σx², Σy² per axis) per part."""
    return np.stack(
        [
            np.stack(
                (
                    x[p].sum(0),
                    y[p].sum(0),
                    (x[p] * y[p]).sum(0),
                    (x[p] ** 2).sum(0),
                    (y[p] ** 2).sum(0),
                )
            )
            for p in parts
        ]
    )


def _corr(s: FloatArray, n: float) -> float:
    """Correlation summed over the axes from statistics ``(5, 3)`` of ``n`` samples."""
    sx, sy, sxy, sxx, syy = s
    cov = np.sum(sxy - sx * sy / n)
    vx = np.sum(sxx - sx**2 / n)
    vy = np.sum(syy - sy**2 / n)
    return float(cov / np.sqrt(vx * vy)) if vx > 0 and vy > 0 else float("nan")


def peak(lags: FloatArray, c: FloatArray) -> float:
    """Lag of the maximum of ``c``, refined by a parabola through it and its neighbours."""
    if not np.isfinite(c).any():
        return float("nan")
    j = int(np.nanargmax(c))
    if j == 0 or j == len(c) - 1:
        return float(lags[j])
    a, b, d = c[j - 1], c[j], c[j + 1]
    den = a - 2 * b + d
    shift = 0.5 * (a - d) / den if den < 0 else 0.0
    return float(lags[j] + shift * (lags[1] - lags[0]))


def curves(
    comps: Sequence[Comparison], lags: FloatArray, idx: NDArray[np.intp]
) -> tuple[FloatArray, FloatArray]:
    """Correlation ``(S, L)`` per comparison over ``lags``, and ``(S, 2, L)`` per half."""
    half = len(idx) // 2
    parts = [np.arange(half), np.arange(half, len(idx))]
    n = np.array([half, len(idx) - half], dtype=np.float64)
    whole = np.empty((len(comps), len(lags)))
    halves = np.empty((len(comps), 2, len(lags)))
    for i, comp in enumerate(comps):
        for j, lag in enumerate(lags):
            x, y = comp.rates(float(lag), idx)
            st = _stats(x, y, parts)
            whole[i, j] = _corr(st.sum(0), n.sum())
            halves[i, :, j] = [_corr(st[h], n[h]) for h in range(2)]
    return whole, halves
