"""A live stream of samples, as carefully as ``magfree track`` treats a file.

:class:`LiveTracker` sits between a source of samples (CSV lines on standard input, Lab Streaming
Layer inlets) and :class:`~magfree.tracking.online.HingeTracker`. For every sample it

- places it in time: with timestamps, a gap of 1.5 sample intervals or more becomes NaN samples
  (a dropout, one output row each, as ``track`` makes NaN rows), a time that does not increase
  is refused (no output, a warning), the rate is checked against the first intervals; without
  timestamps sample ``k`` is at ``k / rate``;
- judges the units by the rule of :mod:`magfree.inputs.plausibility` on the first seconds, and
  again on each later block of samples (:class:`~magfree.app.live_units.UnitJudge`);
- says what the tracker does, one line per event (:class:`~magfree.app.live_events.Events`):
  estimating the axes, axes converged (with their certainty), long dropouts, phases where δ is
  not observable.

Outputs are rows ``(t, joint_angle, heading_offset, rating, q_w, q_x, q_y, q_z)`` (s, rad, rad,
0..1, ``q_S1_S2`` under the declared mounting, ``HingeTracker.quat_rel_segments``), the numbers
of ``track(..., causal=True)`` on the same samples; for a
two-axis joint (``HingeTracker(..., dof=2)``) both angles and, after the quaternion, the middle
frame ``q_S1_mid = R(axis1, α)`` (``HingeTracker.quat_middle``):
``(t, α, β, heading_offset, rating, q_w..q_z, qmid_w..qmid_z)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from ..inputs import plausibility
from ..io import checks
from ..tracking.online import HingeTracker
from .live_events import Events, Notify
from .live_units import SensorColumns, UnitJudge, unit_rule

__all__ = ["LiveTracker", "Row", "SensorColumns", "UnitJudge", "unit_rule"]

FloatArray = NDArray[np.float64]
Row = tuple[float, ...]  # (t, angle(s) rad, δ rad, rating, q_w..q_z[, qmid_w..qmid_z])

GAP = 1.5  # an interval of this many sample intervals or more is a gap (as io.timebase)
RATE_TOLERANCE = 0.01  # --rate against the timestamps (as io.timebase)
RATE_INTERVALS = 10  # the rate of the timestamps is the median of this many first intervals
_GYR2 = plausibility.PLAUSIBLE["gyr"] ** 2  # squared norms beyond the common full scale
_ACC2 = plausibility.PLAUSIBLE["acc"] ** 2
_FULL = plausibility.FULL_SCALE["gyr"]
_ACC_PER_GYR = plausibility.FULL_SCALE["acc"] / plausibility.FULL_SCALE["gyr"]
_BATCH = 16  # NaN samples of a gap from this many on go through update_batch


def _angles(tr: HingeTracker) -> tuple[float, ...]:
    """The joint angle of the latest sample, or a two-axis joint's (α, β), rad."""
    angles = tr.joint_angles
    return (tr.joint_angle,) if angles is None else (float(angles[0]), float(angles[1]))


def _middle(tr: HingeTracker) -> tuple[float, ...]:
    """A two-axis joint's middle frame ``q_S1_mid`` of the latest sample (4 values); () for a
    hinge."""
    m = tr.quat_middle
    return () if m is None else tuple(m.tolist())


class LiveTracker:
    """One live stream through a :class:`HingeTracker`, with the checks of ``track``.

    Parameters
    ----------
    tracker : HingeTracker
        The tracker (its rate is the stream's).
    factors : (12,) array-like
        Multiply the raw values by these for rad/s and m/s² (sensor 1 gyr, acc, sensor 2 gyr,
        acc).
    source : str
        The stream, for messages (``"<stdin>"``, ``"LSL stream 'imu'"``).
    timed : bool
        Samples come with timestamps (s); else sample ``k`` is at ``k / rate``.
    judge : UnitJudge or None
        The unit rule (None: ``--no-unit-check``).
    notify : callable
        Receives one line per event.
    rate_check : (str, str) or None
        Where the rate came from and what to do if the timestamps contradict it, e.g.
        ``("--rate 50 Hz", "leave out --rate")``: the rate is then checked against the median
        of the first intervals of the timestamps. None: not checked (taken from them).
    """

    def __init__(
        self,
        tracker: HingeTracker,
        factors,
        source: str,
        timed: bool,
        judge: UnitJudge | None,
        notify: Notify,
        rate_check: tuple[str, str] | None = None,
    ) -> None:
        self.tr = tracker
        self.rate = tracker.rate
        self.dt = 1.0 / tracker.rate
        self._factors = np.asarray(factors, dtype=np.float64)
        self.source = source
        self.timed = timed
        self.judge = judge
        self.notify = notify
        self.events = Events(tracker, notify)
        self._rate_check = rate_check
        self._intervals: list[float] | None = [] if (timed and rate_check) else None
        self.last_t: float | None = None
        self.first_t: float | None = None
        self.k = 0  # samples fed to the tracker
        self.refused: list[str] = []
        self.gaps = 0
        self.glitches = 0  # samples taken as glitches (dropouts)

    def update(self, t: float | None, raw: list[float], where: str = "") -> list[Row]:
        """One input sample: its time (s; None or NaN: unknown) and its 12 raw values.

        Returns the output rows it gives: one, none (its time was refused), or more (a gap
        before it, filled with NaN samples).
        """
        rows: list[Row] = []
        if not self.timed:
            t = self.k * self.dt
        elif t is None or t != t:  # a line without a readable time: the next instant
            t = (self.last_t + self.dt) if self.last_t is not None else 0.0
        elif self.last_t is not None:
            d = t - self.last_t
            if not d > 0:
                self._refuse(t, where)
                return rows
            if self._intervals is not None:
                self._check_rate(d)
            if d >= GAP * self.dt:
                rows = self._gap(t, d, where)
        self.last_t = t
        if self.first_t is None:
            self.first_t = t
        if self.judge is not None:
            self.judge.add(t, raw)
        si = np.asarray(raw) * self._factors
        missing = not math.isfinite(sum(raw))
        if self.judge is not None and self._glitch(si):
            missing = True
        self.tr.update(si[0:3], si[3:6], si[6:9], si[9:12])
        self.k += 1
        tr = self.tr
        q = tr.quat_rel_segments  # under the declared mounting (Settings.mount)
        self.events.sample(t, missing, self.rate)
        rows.append(
            (t, *_angles(tr), tr.heading_offset, tr.rating, q[0], q[1], q[2], q[3], *_middle(tr))
        )
        return rows

    def _glitch(self, si: FloatArray) -> bool:
        """Make a sensor's values in ``si`` ``(12,)`` (rad/s, m/s²; changed in place) NaN when
        they are a glitch by the rule of :mod:`magfree.inputs.plausibility`: beyond the common full
        scale (35 rad/s, 160 m/s²) while such samples are as few as ``track`` takes for
        glitches (at most 5, or 0.1 % of the samples so far; more are the unit judgement's)."""
        found = False
        for k in (0, 6):
            g, a = si[k : k + 3], si[k + 3 : k + 6]
            if max(abs(g).max(), abs(a).max() / _ACC_PER_GYR) > _FULL:
                continue  # beyond full scale: the tracker's screen takes it (no overflow here)
            if (g @ g > _GYR2 or a @ a > _ACC2) and self.glitches < max(
                plausibility.GLITCH_COUNT, plausibility.GLITCH_FRACTION * self.k
            ):
                si[k : k + 6] = np.nan
                self.glitches += 1
                found = True
        return found

    def _refuse(self, t: float, where: str) -> None:
        self.refused.append(where)
        if len(self.refused) == 1:
            what = "repeats" if t == self.last_t else "goes backwards"
            checks.warn(
                f"{self.source}{where}: time {what} (t = {t:.6g} s after {self.last_t:.6g} s): "
                "sample refused, no output for it; later ones are counted"
            )

    def check_rate(self, times: Iterable[float | None]) -> None:
        """Check the rate against the first timestamps (s) before their samples are tracked:
        a wrong rate is then one error, not first a gap warning for every interval.

        Raises
        ------
        ValueError
            As :meth:`push` does when the rate contradicts the timestamps.
        """
        if self._intervals is None:
            return
        last = None
        for t in times:
            if t is None or t != t:
                continue
            if last is not None and t > last:
                self._check_rate(t - last)
                if self._intervals is None:
                    return
            if last is None or t > last:  # as push: a refused time is not the last one
                last = t
        self._intervals = []  # too few intervals yet: push collects them again

    def _check_rate(self, d: float) -> None:
        assert self._intervals is not None
        self._intervals.append(d)
        if len(self._intervals) < RATE_INTERVALS:
            return
        median = float(np.median(self._intervals))
        self._intervals = None
        if abs(self.rate * median - 1.0) > RATE_TOLERANCE:
            assert self._rate_check is not None
            what, hint = self._rate_check
            raise ValueError(
                f"{what} contradicts the timestamps of {self.source} ({1.0 / median:.6g} Hz "
                f"over their first {RATE_INTERVALS} intervals): {hint}"
            )

    def _gap(self, t: float, d: float, where: str) -> list[Row]:
        """NaN samples for the instants missing before ``t``; one warning naming the times."""
        assert self.last_t is not None
        m = round(d * self.rate) - 1
        times = self.last_t + self.dt * np.arange(1, m + 1)
        self.gaps += 1
        checks.warn(
            f"{self.source}{where}: no samples from t = {self.last_t:.6g} s to {t:.6g} s "
            f"({m} missing at {self.rate:g} Hz): NaN samples there (a dropout)"
        )
        nan3 = np.full(3, np.nan)
        tr = self.tr
        rows: list[Row] = []
        if m >= _BATCH:
            nan = np.full((m, 3), np.nan)
            tr.update_batch(nan, nan, nan, nan)
            c = tr.last_chunk
            q = c.quat_rel_segments
            mid = c.quat_middle
            for j in range(m):  # the rows of the gap: a user expects one each
                angles = c.joint_angle[j : j + 1] if c.joint_angles is None else c.joint_angles[j]
                rows.append(
                    (
                        float(times[j]),
                        *angles.tolist(),
                        float(c.heading_offset[j]),
                        float(c.rating[j]),
                        *q[j].tolist(),
                        *(() if mid is None else mid[j].tolist()),
                    )
                )
            self.events.missing(float(times[0]), m, said=True)
        else:
            self.events.missing(float(times[0]), 0, said=True)
            for j in range(m):
                tr.update(nan3, nan3, nan3, nan3)
                q = tr.quat_rel_segments
                self.events.sample(float(times[j]), True, self.rate)
                rows.append(
                    (
                        float(times[j]),
                        *_angles(tr),
                        tr.heading_offset,
                        tr.rating,
                        *q.tolist(),
                        *_middle(tr),
                    )
                )
        self.k += m
        return rows

    def finish(self) -> None:
        """At the end of the stream: the last judgement and a summary of what was done.

        Raises
        ------
        ValueError
            When the units contradict the data, when the stream gave no output at all, or
            when the motion contradicted a two-axis joint's angle between the axes (its output
            not to be trusted: ``track --causal`` refuses the same recording).
        """
        if self.judge is not None and self.last_t is not None:
            self.judge.finish(self.last_t)
        ev = self.events
        if len(self.refused) > 1:
            checks.warn(
                f"{self.source}: {len(self.refused)} samples refused in all (time not increasing)"
            )
        since = (
            "" if not self.first_t else f" (times from the first sample, t = {self.first_t:.6g} s)"
        )
        for note in self.tr.dropout_notes():
            if note:
                checks.warn(note + since)
        if len(self.refused) > self.k:  # most samples: the time column is wrong, not a glitch
            raise ValueError(
                f"{self.source}: the time column does not increase ({len(self.refused)} of "
                f"{len(self.refused) + self.k} samples refused, their time not after the one "
                "before): check it, or give --no-time to take the samples as consecutive"
            )
        angle = self.tr.axes_angle
        if angle is not None and angle.contradicted:  # said as an event; the end an error
            raise ValueError(
                f"{angle.refusal().removesuffix('; no output')}: the output is not to be trusted"
            )
        if self.k and ev.finite_outputs == 0:
            if ev.estimating:
                raise ValueError(
                    f"hinge axes not identifiable from the motion ({self.tr.axes_status()}): no "
                    f"joint angle in {self.k} samples ({self.k * self.dt:.1f} s) of "
                    f"{self.source}; give --axis1/--axis2 if you know them, or move the joint "
                    "through its range for longer"
                )
            raise ValueError(
                f"{self.source}: no output in {self.k} samples: every sample was a dropout "
                "or no heading window had ended"
            )
