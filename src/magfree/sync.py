"""Time offset between IMU data and a truth (optical motion capture), from the data alone.

An optical system and the IMUs run on two clocks. Their offset biases every error figure against
the truth (the heading-oracle floor included), so it is estimated per recording — never taken as
a constant — before the truth is placed on the IMU time base.

Method (no orientation estimator involved): each gyroscope sample ``k`` is the rate over the
sample interval that ends at it (the convention of VQF, which integrates sample ``k`` into the
orientation at ``t[k]``). For a lag ``L`` the truth's rotation over ``(t[k-1] + L, t[k] + L]``,

    ω_truth[k](L) = 2·log(q(t[k-1] + L)* ⊗ q(t[k] + L)) / (t[k] − t[k-1])     (segment frame),

is compared with ``gyr[k]``. The correlation of the two (means removed per axis, summed over the
axes) is scanned over ``±SEARCH_S`` on a ``COARSE_STEP`` grid, then on a 1 ms grid around the
coarse peak, refined by a parabola through the best grid point and its neighbours, averaged over
the segments. ``L > 0``: the truth runs late; the truth for IMU time ``t`` is read at ``t + L``.

The truth may come at another rate (slerped to the instants needed) and with NaN gaps
(occlusions): only samples whose truth is defined at every lag scanned take part.

For a truth of the relative orientation ``q_S1_S2`` only (no segment orientations), the same
comparison uses the relative rate in S2, ``gyr2 − R(q_S1_S2)ᵀ·gyr1``, against the rotation of
``q_S1_S2`` over the interval.

The truth's segment frames must be the sensor frames (for ``q_S1_S2`` they are by definition).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import quat

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

SEARCH_S = 1.0  # coarse scan ±1 s: finds offsets beyond the plausible ones in order to flag them
COARSE_STEP_S = 0.01
FINE_STEP_S = 0.001
FINE_HALF_S = 0.02  # the 1 ms grid spans ±20 ms around the coarse peak
MAX_PLAUSIBLE_S = 0.5  # a larger offset is refused: different recordings, not two clocks
MIN_MOTION = 0.05  # rad/s: RMS of the gyroscopes (means removed) below this is too little motion
MIN_CORRELATION = 0.5  # a peak below this: the truth does not follow the gyroscopes
MAX_HALVES_S = 0.005  # the first and second half must agree within this, else the peak is flat
MIN_SECONDS = 5.0  # at least this much data with truth
COARSE_SAMPLES = 20000  # the coarse scan uses at most about this many samples (evenly spread)


@dataclass(frozen=True)
class TruthOffset:
    """Estimated time offset of a truth against the IMU clock.

    Attributes
    ----------
    offset_s : float
        ``L``, s: the truth for IMU time ``t`` is read at ``t + L`` (> 0: the truth runs late).
        NaN when no peak was found.
    per_segment_s : tuple of float
        The same from each segment alone, s.
    halves_s : tuple of 2 float
        The same from the first and the second half of the samples, s (their difference is an
        honest measure of the uncertainty).
    correlation : float
        Peak correlation of gyroscope and truth rates, averaged over the segments (1: identical).
    motion : float
        RMS of the gyroscopes over the samples used (means removed), rad/s.
    samples : int
        Samples used (with truth at every lag scanned).
    reason : str
        Empty when the offset is identified and plausible; else why it cannot be used.
    """

    offset_s: float
    per_segment_s: tuple[float, ...]
    halves_s: tuple[float, float]
    correlation: float
    motion: float
    samples: int
    reason: str = ""

    @property
    def ok(self) -> bool:
        """Identified and plausible (``reason`` is empty)."""
        return not self.reason

    def checked(self) -> float:
        """``offset_s``, or a ``ValueError`` saying why it cannot be used."""
        if self.reason:
            raise ValueError(self.reason)
        return self.offset_s

    def __str__(self) -> str:
        segs = ", ".join(f"{1e3 * s:+.1f}" for s in self.per_segment_s)
        return (
            f"{1e3 * self.offset_s:+.1f} ms (segments {segs} ms; halves "
            f"{1e3 * self.halves_s[0]:+.1f} / {1e3 * self.halves_s[1]:+.1f} ms; correlation "
            f"{self.correlation:.3f})"
        )


# A segment: given a lag (s), the measured rates (N, 3) and the truth's rates (N, 3) over each
# sample interval, rad/s, for the samples selected by `idx`.
_Pair = Callable[[float, NDArray[np.intp]], tuple[FloatArray, FloatArray]]


def _interval_times(t: FloatArray) -> tuple[FloatArray, FloatArray]:
    dt = np.diff(t)
    first = np.median(dt) if dt.size else 1.0
    return np.concatenate(([t[0] - first], t[:-1])), t


def _defined(t_src: FloatArray, q_src: FloatArray, lo: FloatArray, hi: FloatArray) -> BoolArray:
    """Whether the truth is defined (no NaN source sample involved) on all of ``[lo, hi]``."""
    bad = np.concatenate(([0], np.cumsum(~np.isfinite(q_src).all(axis=1))))
    i0 = np.searchsorted(t_src, lo, side="right") - 1
    i1 = np.searchsorted(t_src, hi, side="left")
    inside = (i0 >= 0) & (i1 <= len(t_src) - 1)
    i0c = np.clip(i0, 0, len(t_src) - 1)
    i1c = np.clip(i1, 0, len(t_src) - 1)
    return inside & (bad[i1c + 1] - bad[i0c] == 0)


def _truth_rate(t_src, q_src, t0, t1, lag) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Truth's rate (segment frame, rad/s) over ``(t0 + lag, t1 + lag]`` and both ends' q."""
    q0 = quat.resample(t_src, q_src, t0 + lag)
    q1 = quat.resample(t_src, q_src, t1 + lag)
    rate = quat.to_rotvec(quat.multiply(quat.conj(q0), q1)) / (t1 - t0)[:, None]
    return rate, q0, q1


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


def _peak(lags: FloatArray, c: FloatArray) -> float:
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


def _curves(
    pairs: Sequence[_Pair], lags: FloatArray, idx: NDArray[np.intp]
) -> tuple[FloatArray, FloatArray]:
    """Correlation ``(S, L)`` per segment over ``lags``, and ``(S, 2, L)`` per half."""
    half = len(idx) // 2
    parts = [np.arange(half), np.arange(half, len(idx))]
    n = np.array([half, len(idx) - half], dtype=np.float64)
    whole = np.empty((len(pairs), len(lags)))
    halves = np.empty((len(pairs), 2, len(lags)))
    for i, pair in enumerate(pairs):
        for j, lag in enumerate(lags):
            x, y = pair(float(lag), idx)
            st = _stats(x, y, parts)
            whole[i, j] = _corr(st.sum(0), n.sum())
            halves[i, :, j] = [_corr(st[h], n[h]) for h in range(2)]
    return whole, halves


def _estimate(
    pairs: Sequence[_Pair],
    defined: Callable[[float, float], BoolArray],
    gyr_used: Callable[[BoolArray], FloatArray],
    rate: float,
) -> TruthOffset:
    nan2 = (float("nan"), float("nan"))
    n_seg = len(pairs)

    def fail(reason: str, **kw) -> TruthOffset:
        base = dict(
            offset_s=float("nan"),
            per_segment_s=(float("nan"),) * n_seg,
            halves_s=nan2,
            correlation=float("nan"),
            motion=float("nan"),
            samples=0,
        )
        base.update(kw)
        return TruthOffset(reason=reason, **base)

    margin = 1e-6  # the grid's rounding must not reach a missing truth sample
    lags = np.arange(-SEARCH_S, SEARCH_S + COARSE_STEP_S / 2, COARSE_STEP_S)
    ok = defined(lags[0] - margin, lags[-1] + margin)
    if ok.sum() < MIN_SECONDS * rate:
        return fail(
            f"too little data with truth to estimate the time offset ({ok.sum() / rate:.1f} s "
            f"usable; needs {MIN_SECONDS:g} s)",
            samples=int(ok.sum()),
        )
    g = gyr_used(ok)
    motion = float(np.sqrt(np.mean(np.sum((g - g.mean(0)) ** 2, axis=1))))
    if motion < MIN_MOTION:
        return fail(
            f"too little motion to identify the time offset (gyroscope RMS {motion:.3f} rad/s, "
            f"needs {MIN_MOTION:g})",
            motion=motion,
            samples=int(ok.sum()),
        )
    idx = np.flatnonzero(ok)
    idx = idx[:: max(1, len(idx) // COARSE_SAMPLES)]
    coarse, _ = _curves(pairs, lags, idx)
    c0 = float(lags[int(np.nanargmax(np.nanmean(coarse, 0)))])
    # fine scan around the coarse peak, all samples
    lags = c0 + np.arange(-FINE_HALF_S, FINE_HALF_S + FINE_STEP_S / 2, FINE_STEP_S)
    idx = np.flatnonzero(defined(lags[0] - margin, lags[-1] + margin))
    whole, halves = _curves(pairs, lags, idx)
    mean = np.mean(whole, 0)
    offset = _peak(lags, mean)
    per_seg = tuple(_peak(lags, c) for c in whole)
    hv = (_peak(lags, np.mean(halves[:, 0], 0)), _peak(lags, np.mean(halves[:, 1], 0)))
    corr = float(np.nanmax(mean))
    out = dict(
        offset_s=offset,
        per_segment_s=per_seg,
        halves_s=hv,
        correlation=corr,
        motion=motion,
        samples=len(idx),
    )
    if not corr >= MIN_CORRELATION:
        return TruthOffset(
            reason=f"the truth does not follow the gyroscopes (correlation {corr:.2f} at best, "
            f"needs {MIN_CORRELATION:g}): other segments, frames or recordings?",
            **out,
        )
    if abs(c0) >= SEARCH_S - COARSE_STEP_S / 2:
        return TruthOffset(
            reason=f"no correlation peak within ±{SEARCH_S:g} s: the time offset is not "
            "identifiable",
            **out,
        )
    if not abs(hv[0] - hv[1]) <= MAX_HALVES_S:
        return TruthOffset(
            reason="the correlation peak is flat: the first and second half give "
            f"{1e3 * hv[0]:+.1f} and {1e3 * hv[1]:+.1f} ms (more varied motion is needed to "
            "identify the time offset)",
            **out,
        )
    if abs(offset) > MAX_PLAUSIBLE_S:
        return TruthOffset(
            reason=f"implausibly large time offset {offset:+.3f} s between the IMUs and the "
            f"truth (more than {MAX_PLAUSIBLE_S:g} s): are they from the same recording?",
            **out,
        )
    return TruthOffset(**out)


def _prepare(t, rate, n, t_truth, q_list):
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate}")
    t = np.arange(n) / rate if t is None else np.asarray(t, dtype=np.float64)
    if t.shape != (n,):
        raise ValueError(f"t must have shape ({n},), got {t.shape}")
    t_src = t if t_truth is None else np.asarray(t_truth, dtype=np.float64)
    for q in q_list:
        if q.shape != (len(t_src), 4):
            raise ValueError(f"truth quaternions must have shape ({len(t_src)}, 4), got {q.shape}")
    if len(t_src) < 2 or not np.all(np.diff(t_src) > 0):
        raise ValueError("the truth's times must be increasing (at least 2 samples)")
    return t, t_src


def estimate_truth_offset(
    gyr: Sequence[ArrayLike],
    q_truth: Sequence[ArrayLike],
    rate: float,
    t_truth: ArrayLike | None = None,
    t: ArrayLike | None = None,
) -> TruthOffset:
    """Time offset of the truth's segment orientations against the IMUs' gyroscopes.

    Parameters
    ----------
    gyr : sequence of (N, 3) arrays
        Gyroscope of each segment's sensor, rad/s, in the sensor frame (NaN rows: dropouts).
    q_truth : sequence of (M, 4) arrays
        True orientation ``q_R_S`` of the same segments (sensor to any fixed frame R), NaN rows
        where the truth is missing (occlusions).
    rate : float
        IMU sampling rate, Hz.
    t_truth : (M,) array, optional
        Times of the truth samples on the IMU clock, s, before the offset (e.g.
        ``arange(M)/30`` for a 30 Hz truth that starts with the IMUs). Default: the IMU times
        (a truth already on the IMU time base).
    t : (N,) array, optional
        IMU sample times, s. Default ``arange(N)/rate``.

    Returns
    -------
    TruthOffset
        ``offset_s = L``: read the truth for IMU time ``t`` at ``t + L``. Check ``.ok`` /
        ``.reason`` (too little motion, flat peak, no match, > 0.5 s) or call ``.checked()``.
    """
    g_list = [np.asarray(g, dtype=np.float64) for g in gyr]
    q_list = [quat.as_quat(q) for q in q_truth]
    if not g_list or len(g_list) != len(q_list):
        raise ValueError("give one truth orientation series per gyroscope (at least one)")
    n = len(g_list[0])
    if any(g.shape != (n, 3) for g in g_list):
        raise ValueError(f"gyroscopes must all have shape ({n}, 3)")
    t, t_src = _prepare(t, rate, n, t_truth, q_list)
    t0, t1 = _interval_times(t)

    def pair_of(g: FloatArray, q: FloatArray) -> _Pair:
        def pair(lag: float, idx):
            w, _, _ = _truth_rate(t_src, q, t0[idx], t1[idx], lag)
            return g[idx], w

        return pair

    gyr_ok = np.all([np.isfinite(g).all(1) for g in g_list], axis=0)

    def defined(lo: float, hi: float) -> BoolArray:
        d = gyr_ok.copy()
        for q in q_list:
            d &= _defined(t_src, q, t0 + lo, t1 + hi)
        return d

    return _estimate(
        [pair_of(g, q) for g, q in zip(g_list, q_list, strict=True)],
        defined,
        lambda ok: np.concatenate([g[ok] for g in g_list]),
        rate,
    )


def estimate_relative_truth_offset(
    gyr1: ArrayLike,
    gyr2: ArrayLike,
    q_rel: ArrayLike,
    rate: float,
    t_truth: ArrayLike | None = None,
    t: ArrayLike | None = None,
) -> TruthOffset:
    """Time offset of a truth of ``q_S1_S2`` only (no segment orientations) against the IMUs.

    Compares the relative rate ``gyr2 − R(q_S1_S2)ᵀ·gyr1`` (in S2, rad/s) with the rotation of
    the truth ``q_S1_S2`` over each sample interval; otherwise as :func:`estimate_truth_offset`
    (the same parameters, with ``q_rel`` ``(M, 4)`` the true ``q_S1_S2``). A hinge's relative
    rate lies along the axis, so this sees less motion than the segments' own rates.
    """
    g1 = np.asarray(gyr1, dtype=np.float64)
    g2 = np.asarray(gyr2, dtype=np.float64)
    q = quat.as_quat(q_rel)
    n = len(g1)
    if g1.shape != (n, 3) or g2.shape != (n, 3):
        raise ValueError(f"gyr1 and gyr2 must both have shape ({n}, 3)")
    t, t_src = _prepare(t, rate, n, t_truth, [q])
    t0, t1 = _interval_times(t)

    def pair(lag: float, idx):
        w, q0, q1 = _truth_rate(t_src, q, t0[idx], t1[idx], lag)
        mid = quat.slerp(q0, q1, 0.5)
        return g2[idx] - quat.rotate(quat.conj(mid), g1[idx]), w

    gyr_ok = np.isfinite(g1).all(1) & np.isfinite(g2).all(1)

    def defined(lo: float, hi: float) -> BoolArray:
        return gyr_ok & _defined(t_src, q, t0 + lo, t1 + hi)

    def used(ok: BoolArray) -> FloatArray:
        return g2[ok] - quat.rotate(quat.conj(quat.resample(t_src, q, t[ok])), g1[ok])

    return _estimate([pair], defined, used, rate)


@dataclass(frozen=True)
class SyncedTruth:
    """A truth of ``q_S1_S2`` placed on the IMU time base after its time offset.

    Attributes
    ----------
    quat_rel : (N, 4) array
        True ``q_S1_S2`` at the IMU sample times (NaN without truth).
    offset_s : float
        The offset applied, s: the truth for IMU time ``t`` was read at ``t + offset_s``.
    mode : {"auto", "given", "off"}
        Estimated from the data, given by the user, or no offset.
    estimate : TruthOffset or None
        The estimate (``mode == "auto"``).
    """

    quat_rel: FloatArray
    offset_s: float
    mode: str
    estimate: TruthOffset | None = None


def sync_mode(sync: str | float) -> tuple[str, float]:
    """``"auto"``, ``"off"`` or an offset in s → ``(mode, offset_s)``; refuses > 0.5 s."""
    if isinstance(sync, str):
        if sync in ("auto", "off"):
            return sync, 0.0
        raise ValueError(f"sync must be 'auto', 'off' or an offset in s, got {sync!r}")
    offset = float(sync)
    if not np.isfinite(offset):
        raise ValueError(f"the truth's time offset must be finite, got {offset}")
    if abs(offset) > MAX_PLAUSIBLE_S:
        raise ValueError(
            f"implausibly large time offset {offset:+.3f} s for the truth (more than "
            f"{MAX_PLAUSIBLE_S:g} s)"
        )
    return "given", offset


def sync_truth(
    t: ArrayLike,
    rate: float,
    gyr1: ArrayLike,
    gyr2: ArrayLike,
    t_truth: ArrayLike,
    quat_rel: ArrayLike | None = None,
    segments: tuple[ArrayLike, ArrayLike] | None = None,
    sync: str | float = "auto",
) -> SyncedTruth:
    """Estimate (or take) the truth's time offset and slerp the truth onto the IMU times.

    The offset is applied to the times at which the truth is read, before the slerp: no sample
    is shifted, and a truth at another rate stays exact.

    Parameters
    ----------
    t : (N,) array
        IMU sample times, s.
    rate : float
        IMU sampling rate, Hz.
    gyr1, gyr2 : (N, 3) arrays
        Gyroscopes of sensor 1 (S1) and 2 (S2), rad/s.
    t_truth : (M,) array
        Times of the truth samples on the IMU clock before the offset, s.
    quat_rel : (M, 4) array, optional
        True ``q_S1_S2`` (when the segment orientations are not known).
    segments : tuple of 2 (M, 4) arrays, optional
        True orientations ``q_R_S1``, ``q_R_S2`` of both segments (preferred: each is compared
        with its own gyroscope); ``q_S1_S2 = inverse(q_R_S1) ⊗ q_R_S2``.
    sync : "auto", "off" or float
        Estimate the offset, use none, or use this one (s).

    Raises
    ------
    ValueError
        With ``"auto"`` when the offset is not identifiable or implausibly large (the reason, and
        that an offset can be given instead); a given offset beyond 0.5 s.
    """
    mode, offset = sync_mode(sync)
    t = np.asarray(t, dtype=np.float64)
    t_truth = np.asarray(t_truth, dtype=np.float64)
    estimate = None
    if mode == "auto":
        if segments is not None:
            estimate = estimate_truth_offset([gyr1, gyr2], segments, rate, t_truth, t)
        else:
            estimate = estimate_relative_truth_offset(gyr1, gyr2, quat_rel, rate, t_truth, t)
        if not estimate.ok:
            raise ValueError(
                f"truth time offset: {estimate.reason}; give it (sync in s / --sync MS) or "
                "turn it off (--sync off)"
            )
        offset = estimate.offset_s
    if segments is not None:
        qa = quat.resample(t_truth, segments[0], t + offset)
        qb = quat.resample(t_truth, segments[1], t + offset)
        q = quat.multiply(quat.conj(qa), qb)
    else:
        q = quat.resample(t_truth, quat_rel, t + offset)
    return SyncedTruth(quat_rel=q, offset_s=offset, mode=mode, estimate=estimate)
