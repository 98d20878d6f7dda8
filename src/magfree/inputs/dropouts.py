"""Dropouts: samples of a sensor with a NaN value, and what the tracker does with them.

Policy (the same for offline and causal tracking, except where the future is needed):

- A gap of at most ``Settings.max_bridge_gap`` seconds is **bridged**. Offline, the gyroscope
  and accelerometer are interpolated linearly across it; causally (the future is unknown), the
  first ``max_bridge_gap`` seconds of any gap repeat the last sample before it. Outputs exist
  there, estimated from the bridged signals.
- The rest of a longer gap gives **no output** (NaN). The sensor's orientation filter starts
  anew after it and so does the heading estimate, which converges again from the motion.

Every dropout is reported in one warning (:func:`describe`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .validate import finite_rows_sum

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]


def runs(mask: BoolArray) -> tuple[IntArray, IntArray]:
    """Start and stop indices (stop exclusive) of the runs of True in ``mask`` ``(N,)``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return edges[::2], edges[1::2]


@dataclass(frozen=True)
class GapPlan:
    """What happens to one sensor's samples (offline policy).

    Attributes
    ----------
    missing : (N,) bool array
        Samples with a NaN value in the gyroscope or accelerometer.
    bridged : (N,) bool array
        Missing samples filled by interpolation (gaps of at most ``max_bridge_gap``).
    segments : list of (start, stop)
        Runs of samples with output, between the long gaps; each is fused on its own.
    gaps : list of (start, stop, bridged)
        Every gap, in samples, and whether it was bridged.
    """

    missing: BoolArray
    bridged: BoolArray
    segments: list[tuple[int, int]]
    gaps: list[tuple[int, int, bool]]


def missing_rows(signals: Sequence[FloatArray]) -> BoolArray:
    """Rows ``(N,)`` where any of one sensor's ``signals`` ``(N, 3)`` has a non-finite value."""
    missing = np.zeros(len(signals[0]), dtype=bool)
    for x in signals:
        missing |= ~np.isfinite(finite_rows_sum(x))
    return missing


def plan_offline(signals: Sequence[FloatArray], rate: float, max_bridge_gap: float) -> GapPlan:
    """Decide, for one sensor, which gaps are bridged and where the recording is split.

    ``signals`` are the sensor's ``(N, 3)`` arrays (gyroscope, accelerometer[, magnetometer]).
    A gap touching the start or the end of the recording cannot be interpolated and is never
    bridged.
    """
    n = len(signals[0])
    missing = missing_rows(signals)
    starts, stops = runs(missing)
    limit = max_bridge_gap * rate
    bridged = np.zeros(n, dtype=bool)
    gaps = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):  # one step per gap
        ok = (b - a) <= limit and a > 0 and b < n
        gaps.append((a, b, ok))
        if ok:
            bridged[a:b] = True
    keep = ~missing | bridged
    seg_starts, seg_stops = runs(keep)
    return GapPlan(
        missing, bridged, list(zip(seg_starts.tolist(), seg_stops.tolist(), strict=True)), gaps
    )


def interpolate(x: FloatArray, plan: GapPlan) -> FloatArray:
    """``x`` ``(N, 3)`` with the bridged samples interpolated linearly (a copy; NaN elsewhere)."""
    if not plan.bridged.any():
        return x
    out = np.array(x, dtype=np.float64, copy=True)
    good = ~plan.missing
    idx = np.arange(len(x))
    for c in range(out.shape[1]):
        out[plan.bridged, c] = np.interp(idx[plan.bridged], idx[good], x[good, c])
    return out


def describe(name: str, gaps: list[tuple[int, int, bool]], rate: float, causal: bool) -> str:
    """One sentence on a sensor's gaps for the warning, or "" when it has none."""
    if not gaps:
        return ""
    total = sum(b - a for a, b, _ in gaps) / rate
    bridged = [g for g in gaps if g[2]]
    long = [g for g in gaps if not g[2]]
    how = "held at the last sample" if causal else "interpolated linearly"
    parts = [f"{name}: {len(gaps)} dropout(s), {total:.3g} s of samples with NaN"]
    if bridged:
        parts.append(f"{len(bridged)} short one(s) bridged ({how})")
    if long:
        where = ", ".join(f"{a / rate:.2f}–{b / rate:.2f} s" for a, b, _ in long[:5])
        more = f" and {len(long) - 5} more" if len(long) > 5 else ""
        parts.append(
            f"{len(long)} too long to bridge ({where}{more}): no output there, tracking "
            "starts anew after"
        )
    return "; ".join(parts)


class CausalGaps:
    """The causal dropout policy for one sensor, as a state machine over the stream.

    The first ``k = floor(max_bridge_gap · rate)`` samples of a gap repeat the last finite
    sample (zero-order hold); later samples of the gap are skipped; the first finite sample
    after a skipped one asks for a reset of the sensor's filter and of the heading estimate.
    :meth:`bridge` handles a chunk vectorised, :meth:`bridge_one` one sample; both keep the
    same state. Memory is bounded: gap statistics, not a list of gaps.
    """

    def __init__(self, rate: float, max_bridge_gap: float) -> None:
        self.rate = rate
        self.k = int(np.floor(max_bridge_gap * rate + 1e-9))
        self.gap = 0  # length of the gap in progress, samples
        self.last: tuple[FloatArray, FloatArray] | None = None  # last finite (gyr, acc)
        self.n = 0  # samples seen
        self.gaps = 0  # finished and open gaps
        self.missing = 0  # missing samples in all
        self.long_gaps = 0
        self.first_long: list[tuple[int, int]] = []  # up to 5 (start, stop), absolute samples
        self._gap_start = 0

    def bridge(
        self, gyr: FloatArray, acc: FloatArray
    ) -> tuple[FloatArray, FloatArray, BoolArray, BoolArray]:
        """One chunk ``(n, 3)``: filled signals, rows to skip, rows before which to reset."""
        n = len(gyr)
        if self.gap == 0 and np.isfinite(gyr.sum() + acc.sum()):  # no dropout: one sum each
            self.last = (gyr[-1], acc[-1]) if n else self.last
            self.n += n
            return gyr, acc, np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        idx = np.arange(n)
        missing = ~np.isfinite(finite_rows_sum(gyr) + finite_rows_sum(acc))
        last_idx = np.maximum.accumulate(np.where(missing, -1, idx))
        pos = np.where(last_idx >= 0, idx - last_idx, idx + 1 + self.gap)  # place in the gap
        pos[~missing] = 0
        can_hold = (last_idx >= 0) | (self.last is not None)
        bridged = missing & (pos <= self.k) & can_hold
        skipped = missing & ~bridged
        prev_skipped = np.concatenate(
            ([self.gap > self.k or (self.gap > 0 and self.last is None)], skipped[:-1])
        )
        reset = ~missing & prev_skipped
        gyr_f, acc_f = gyr, acc
        if bridged.any():
            gyr_f, acc_f = gyr.copy(), acc.copy()
            src = last_idx[bridged]
            from_chunk = src >= 0
            rows = np.flatnonzero(bridged)
            gyr_f[rows[from_chunk]] = gyr[src[from_chunk]]
            acc_f[rows[from_chunk]] = acc[src[from_chunk]]
            if (~from_chunk).any() and self.last is not None:
                gyr_f[rows[~from_chunk]] = self.last[0]
                acc_f[rows[~from_chunk]] = self.last[1]
        self._count_gaps(missing)
        if (~missing).any():
            j = int(np.flatnonzero(~missing)[-1])
            self.last = (gyr[j], acc[j])
        self.gap = int(pos[-1]) if missing[-1] else 0
        self.n += n
        return gyr_f, acc_f, skipped, reset

    def bridge_one(
        self, gyr: FloatArray, acc: FloatArray, finite: bool
    ) -> tuple[FloatArray, FloatArray, bool, bool]:
        """One sample: (gyr, acc) to use, skip it, reset before it."""
        reset = False
        skip = False
        if finite:
            if self.gap:
                self._end_gap(self.n)
                reset = self.gap > self.k or self.last is None
            self.gap = 0
            self.last = (gyr, acc)
        else:
            if self.gap == 0:
                self.gaps += 1
                self._gap_start = self.n
            self.gap += 1
            self.missing += 1
            if self.gap <= self.k and self.last is not None:
                gyr, acc = self.last
            else:
                skip = True
        self.n += 1
        return gyr, acc, skip, reset

    def _count_gaps(self, missing: BoolArray) -> None:
        """Update the gap statistics with a chunk's missing rows (before ``self.n`` moves)."""
        n = len(missing)
        if self.gap and n and not missing[0]:  # the open gap ended with the previous chunk
            self._end_gap(self.n)
        starts, stops = runs(missing)
        for a, b in zip(starts.tolist(), stops.tolist(), strict=True):  # one step per gap
            if not (a == 0 and self.gap):  # a new gap (else: the open one goes on)
                self.gaps += 1
                self._gap_start = self.n + a
            self.missing += b - a
            if b < n:
                self._end_gap(self.n + b)

    def _end_gap(self, stop: int) -> None:
        if stop - self._gap_start > self.k:
            self.long_gaps += 1
            if len(self.first_long) < 5:
                self.first_long.append((self._gap_start, stop))

    def describe(self, name: str) -> str:
        """One sentence on this sensor's dropouts so far, or ""."""
        if not self.gaps:
            return ""
        long = self.long_gaps + (1 if self.gap > self.k else 0)
        parts = [
            f"{name}: {self.gaps} dropout(s), {self.missing / self.rate:.3g} s of samples with NaN"
        ]
        short = self.gaps - long
        if short:
            parts.append(f"{short} short one(s) bridged (held at the last sample)")
        if long:
            listed = list(self.first_long)
            if self.gap > self.k and len(listed) < 5:
                listed.append((self._gap_start, self.n))
            where = ", ".join(f"{a / self.rate:.2f}–{b / self.rate:.2f} s" for a, b in listed)
            parts.append(
                f"{long} too long to bridge ({where}): no output after their first "
                f"{self.k / self.rate:.3g} s, tracking starts anew after"
            )
        return "; ".join(parts)
