"""Time offset between IMU data and a truth (optical motion capture), from the data alone.

An optical system and the IMUs run on two clocks. Their offset biases every error figure against
the truth (the heading-oracle floor included), so it is estimated per recording — never taken as
a constant — before the truth is placed on the IMU time base.

Method (no orientation estimator involved): each gyroscope sample ``k`` is the rate over the
sample interval that ends at it (the convention of VQF, which integrates sample ``k`` into the
orientation at ``t[k]``). For a lag ``L`` the truth's rotation over ``(t[k-1] + L, t[k] + L]``,

    ω_truth[k](L) = 2·log(q(t[k-1] + L)* ⊗ q(t[k] + L)) / (t[k] − t[k-1])     (segment frame),

is compared with ``gyr[k]``. For a truth sparser than the IMU samples (30 Hz optical against
100 Hz) the same comparison is made on the truth's own intervals instead: its exact rotation
between two samples against the gyroscope's mean over that interval shifted back by ``L``
(from the gyroscope's integral, piecewise linear between its samples) — interpolating the denser
series keeps the correlation smooth in ``L`` (slerping a 30 Hz truth biases the peak by up to
±1.2 ms). The correlation of the two (means removed per axis, summed over the axes) is scanned
over ``±SEARCH_S`` on a ``COARSE_STEP_S`` grid, then on a 1 ms grid around the coarse peak,
refined by a parabola through the best grid point and its neighbours, and averaged over the
segments. The coarse scan uses an even subsample of at most ``COARSE_SAMPLES`` intervals, the
fine one at most ``FINE_SAMPLES`` (1 hour at 100 Hz with a 30 Hz truth: about 10 s).
``L > 0``: the truth runs late; the truth for IMU time ``t`` is read at ``t + L``.

Periodic motion (a robot repeating one path) makes peaks one period apart alike; a second
peak within ``RIVAL_MARGIN`` of the best is refused as ambiguous.

The truth may have NaN gaps (occlusions): only intervals whose data are defined at every lag
scanned take part. Truth samples between which it turns far faster than the gyroscopes ever do
(glitches: a marker swap, a jump) count as missing.

For a truth of the relative orientation ``q_S1_S2`` only (no segment orientations), the same
comparison uses the relative rate in S2, ``gyr2 − R(q_S1_S2)ᵀ·gyr1``, against the rotation of
``q_S1_S2`` over the interval.

The truth's segment frames must be the sensor frames (for ``q_S1_S2`` they are by definition).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import quat
from ._sync_compare import (  # noqa: F401  (RATE_MARGIN, SPARSER: documented here)
    RATE_MARGIN,
    SPARSER,
    Comparison,
    OnTruthIntervals,
    curves,
    make_comparison,
    peak,
)

__all__ = [
    "SyncedTruth",
    "TruthOffset",
    "estimate_relative_truth_offset",
    "estimate_truth_offset",
    "sync_mode",
    "sync_truth",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

SEARCH_S = 1.0  # coarse scan ±1 s: finds offsets beyond the plausible ones in order to flag them
COARSE_STEP_S = 0.01
FINE_STEP_S = 0.001
FINE_HALF_S = 0.015  # the 1 ms grid spans ±15 ms around the coarse peak
MAX_PLAUSIBLE_S = 0.5  # a larger offset is refused: different recordings, not two clocks
MIN_MOTION = 0.05  # rad/s: RMS of the gyroscopes (means removed) below this is too little motion
MIN_CORRELATION = 0.5  # a peak below this: the truth does not follow the gyroscopes
MAX_HALVES_S = 0.005  # the first and second half must agree within this, else the peak is flat
MIN_SECONDS = 5.0  # at least this much data with truth
_STILL_TRUTH = "no correlation: a truth series that does not turn while its gyroscope does"
RIVAL_MARGIN = 0.02  # another correlation peak this close to the best: ambiguous (periodic)
RIVAL_SEPARATION_S = 0.05  # ... and at least this far from it
COARSE_SAMPLES = 10000  # the coarse scans use at most about this many samples (evenly spread)
FINE_SAMPLES = 100000  # and the fine scan at most about this many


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
        Intervals compared in the final scan (IMU sample intervals, or the truth's own for a
        truth sparser than the IMU samples), each with data at every lag scanned.
    reason : str
        Empty when the offset is identified and plausible; else why it cannot be used.
    relative : bool
        Estimated from the relative rate against a truth of ``q_S1_S2`` only
        (``per_segment_s`` then holds that one estimate).
    """

    offset_s: float
    per_segment_s: tuple[float, ...]
    halves_s: tuple[float, float]
    correlation: float
    motion: float
    samples: int
    reason: str = ""
    relative: bool = False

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
        if self.relative:
            source = "from the relative rate of q_S1_S2"
        else:
            source = "segments " + ", ".join(f"{1e3 * s:+.1f}" for s in self.per_segment_s) + " ms"
        return (
            f"{1e3 * self.offset_s:+.1f} ms ({source}; halves "
            f"{1e3 * self.halves_s[0]:+.1f} / {1e3 * self.halves_s[1]:+.1f} ms; correlation "
            f"{self.correlation:.3f})"
        )


def _motion(gyr: FloatArray) -> float:
    """RMS of the rates (means removed), rad/s."""
    g = gyr[np.isfinite(gyr).all(1)]
    return float(np.sqrt(np.mean(np.sum((g - g.mean(0)) ** 2, axis=1)))) if len(g) else 0.0


def _estimate(comps: Sequence[Comparison], interval: float, motion: float) -> TruthOffset:
    """The scans and the checks; ``interval``: the comparisons' interval, s."""
    n_seg = len(comps)
    nan = float("nan")
    margin = 1e-6  # the grid's rounding must not reach a missing sample

    def defined(lo: float, hi: float) -> BoolArray:
        return np.logical_and.reduce([c.defined(lo - margin, hi + margin) for c in comps])

    def fail(reason: str, samples: int) -> TruthOffset:
        return TruthOffset(nan, (nan,) * n_seg, (nan, nan), nan, motion, samples, reason)

    lags = np.arange(-SEARCH_S, SEARCH_S + COARSE_STEP_S / 2, COARSE_STEP_S)
    ok = defined(lags[0], lags[-1])
    if ok.sum() * interval < MIN_SECONDS:
        return fail(
            "too little data with truth to estimate the time offset "
            f"({ok.sum() * interval:.1f} s usable; needs {MIN_SECONDS:g} s)",
            int(ok.sum()),
        )
    if motion < MIN_MOTION:
        return fail(
            f"too little motion to identify the time offset (gyroscope RMS {motion:.3f} rad/s, "
            f"needs {MIN_MOTION:g})",
            int(ok.sum()),
        )

    def scan(lags: FloatArray, at_most: int):
        idx = np.flatnonzero(defined(lags[0], lags[-1]))
        idx = idx[:: max(1, len(idx) // at_most)]
        return *curves(comps, lags, idx), idx

    coarse, _, _ = scan(lags, COARSE_SAMPLES)
    with np.errstate(invalid="ignore"):
        curve = np.nanmean(coarse, 0) if np.isfinite(coarse).any() else coarse[0]
    if not np.isfinite(curve).any():
        return fail(f"the truth does not follow the gyroscopes ({_STILL_TRUTH})", int(ok.sum()))
    best = int(np.nanargmax(curve))
    c0 = float(lags[best])
    rival = _rival_peak(lags, curve, best)
    if rival is not None:
        return fail(
            f"the time offset is ambiguous: the correlation peaks alike at {1e3 * c0:+.0f} ms "
            f"({curve[best]:.3f}) and {1e3 * lags[rival]:+.0f} ms ({curve[rival]:.3f}), as in "
            "periodic motion (more varied motion is needed, or give the offset)",
            int(ok.sum()),
        )
    # a 1 ms grid around the coarse peak
    for c in comps:
        c.prepare(c0)
    lags = c0 + np.arange(-FINE_HALF_S, FINE_HALF_S + FINE_STEP_S / 2, FINE_STEP_S)
    whole, halves, idx = scan(lags, FINE_SAMPLES)
    mean = np.mean(whole, 0)
    offset = peak(lags, mean)
    hv = (peak(lags, np.mean(halves[:, 0], 0)), peak(lags, np.mean(halves[:, 1], 0)))
    corr = float(np.nanmax(mean)) if np.isfinite(mean).any() else nan
    out = dict(
        offset_s=offset,
        per_segment_s=tuple(peak(lags, c) for c in whole),
        halves_s=hv,
        correlation=corr,
        motion=motion,
        samples=len(idx),
    )
    if not corr >= MIN_CORRELATION:
        return TruthOffset(
            reason="the truth does not follow the gyroscopes ("
            + (
                f"correlation {corr:.2f} at best, needs {MIN_CORRELATION:g}"
                if np.isfinite(corr)
                else _STILL_TRUTH
            )
            + "): other segments, frames or recordings?",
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


def _rival_peak(lags: FloatArray, curve: FloatArray, best: int) -> int | None:
    """Index of another local maximum of ``curve`` at least :data:`RIVAL_SEPARATION_S` from the
    best one and within :data:`RIVAL_MARGIN` of its correlation (periodic motion), else None."""
    c = np.where(np.isfinite(curve), curve, -np.inf)
    inner = np.flatnonzero((c[1:-1] >= c[:-2]) & (c[1:-1] >= c[2:])) + 1
    far = inner[np.abs(lags[inner] - lags[best]) >= RIVAL_SEPARATION_S]
    close = far[c[far] >= c[best] - RIVAL_MARGIN]
    return int(close[np.argmax(c[close])]) if close.size else None


def _prepare(t, rate, n, t_truth, q_list):
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate}")
    t = np.arange(n) / rate if t is None else np.asarray(t, dtype=np.float64)
    if t.shape != (n,) or n < 2:
        raise ValueError(f"t must have shape ({n},) with at least 2 samples, got {t.shape}")
    t_src = t if t_truth is None else np.asarray(t_truth, dtype=np.float64)
    for q in q_list:
        if q.shape != (len(t_src), 4):
            raise ValueError(f"truth quaternions must have shape ({len(t_src)}, 4), got {q.shape}")
    if len(t_src) < 2 or not np.all(np.diff(t_src) > 0):
        raise ValueError("the truth's times must be increasing (at least 2 samples)")
    return t, t_src


def _lag0_ok(t: FloatArray, t_src: FloatArray, q_list: Sequence[FloatArray]) -> BoolArray:
    """IMU samples at which every truth series is defined (no offset)."""
    return np.logical_and.reduce([np.isfinite(quat.resample(t_src, q, t)).all(1) for q in q_list])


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
    comps = [make_comparison(t, t_src, q, g) for g, q in zip(g_list, q_list, strict=True)]
    ok = _lag0_ok(t, t_src, q_list)
    motion = _motion(np.concatenate([g[ok] for g in g_list]))
    return _estimate(comps, _interval(comps[0], t, t_src), motion)


def _interval(comp: Comparison, t: FloatArray, t_src: FloatArray) -> float:
    return float(np.median(np.diff(t_src if isinstance(comp, OnTruthIntervals) else t)))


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
    the truth ``q_S1_S2`` over each interval; otherwise as :func:`estimate_truth_offset` (the
    same parameters, with ``q_rel`` ``(M, 4)`` the true ``q_S1_S2``). A hinge's relative rate
    lies along the axis, so this sees less motion than the segments' own rates.
    """
    g1 = np.asarray(gyr1, dtype=np.float64)
    g2 = np.asarray(gyr2, dtype=np.float64)
    q = quat.as_quat(q_rel)
    n = len(g1)
    if g1.shape != (n, 3) or g2.shape != (n, 3):
        raise ValueError(f"gyr1 and gyr2 must both have shape ({n}, 3)")
    t, t_src = _prepare(t, rate, n, t_truth, [q])
    comp = make_comparison(t, t_src, q, g2, g1)
    q_t = quat.resample(t_src, q, t)
    motion = _motion(g2 - quat.rotate(quat.conj(q_t), g1))
    return replace(_estimate([comp], _interval(comp, t, t_src), motion), relative=True)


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
