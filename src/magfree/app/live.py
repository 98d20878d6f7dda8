"""A live stream of samples, as carefully as ``magfree track`` treats a file.

:class:`LiveTracker` sits between a source of samples (CSV lines on standard input, Lab Streaming
Layer inlets) and :class:`~magfree.tracking.online.HingeTracker`. For every sample it

- places it in time: with timestamps, a gap of 1.5 sample intervals or more becomes NaN samples
  (a dropout, one output row each, as ``track`` makes NaN rows), a time that does not increase
  is refused (no output, a warning), the rate is checked against the first intervals; without
  timestamps sample ``k`` is at ``k / rate``;
- judges the units by the rule of :mod:`magfree.io.checks` on the first seconds, and again on each
  later block of samples (:class:`UnitJudge`);
- says what the tracker does, one line per event (:class:`Events`): estimating the axes, axes
  converged (with their certainty), long dropouts, phases where δ is not observable.

Outputs are rows ``(t, joint_angle, heading_offset, rating, q_w, q_x, q_y, q_z)`` (s, rad, rad,
0..1, ``q_S1_S2``), the numbers of ``track(..., causal=True)`` on the same samples; for a
two-axis joint (``HingeTracker(..., dof=2)``) both angles, ``(t, α, β, heading_offset, ...)``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..inputs import plausibility
from ..inputs.quality import describe_phases
from ..io import checks
from ..io.imu import ColumnMap
from ..tracking.online import HingeTracker

FloatArray = NDArray[np.float64]
Row = tuple[float, ...]  # (t, angle(s) rad, δ rad, rating, q_w, q_x, q_y, q_z)
Notify = Callable[[str], None]

GAP = 1.5  # an interval of this many sample intervals or more is a gap (as io.timebase)
RATE_TOLERANCE = 0.01  # --rate against the timestamps (as io.timebase)
RATE_INTERVALS = 10  # the rate of the timestamps is the median of this many first intervals
JUDGE_FIRST = 2.0  # s: the units are judged on the first seconds ...
JUDGE_BLOCK = 10.0  # s: ... and re-judged on each later block of this length
LOW_RATING = 0.25  # δ not observable: rating below this (as quality.unobservable_phases) ...
LOW_RATING_MIN = 2.0  # s: ... for at least this long
_GYR2 = plausibility.PLAUSIBLE["gyr"] ** 2  # squared norms beyond the common full scale
_ACC2 = plausibility.PLAUSIBLE["acc"] ** 2
_FULL = plausibility.FULL_SCALE["gyr"]
_ACC_PER_GYR = plausibility.FULL_SCALE["acc"] / plausibility.FULL_SCALE["gyr"]
_BATCH = 16  # NaN samples of a gap from this many on go through update_batch


@dataclass(frozen=True)
class SensorColumns:
    """Where one sensor's values are in a sample of 12, and what they are, for messages.

    Attributes
    ----------
    source : str
        The sensor's source (``"<stdin> (imu1_ columns)"``, an LSL stream).
    gyr, acc : slice
        Its gyroscope and accelerometer values in the 12 raw values of a sample.
    gyr_unit, acc_unit : str
        The units the values are in (e.g. ``"deg/s"``, ``"g"``).
    gyr_names, acc_names : str
        The columns or channels, e.g. ``"imu1_gyr_x..imu1_gyr_z"``.
    """

    source: str
    gyr: slice
    acc: slice
    gyr_unit: str
    acc_unit: str
    gyr_names: str
    acc_names: str

    @classmethod
    def of(cls, source: str, m: ColumnMap, names: list[str], k: int) -> SensorColumns:
        """Sensor ``k + 1`` (``k`` = 0, 1: its place in a sample) found by ``m`` in ``names``."""
        g, a = [names[i] for i in m.gyr], [names[i] for i in m.acc]
        return cls(
            source=source,
            gyr=slice(6 * k, 6 * k + 3),
            acc=slice(6 * k + 3, 6 * k + 6),
            gyr_unit=m.gyr_unit,
            acc_unit=m.acc_unit,
            gyr_names=f"{g[0]}..{g[-1]}",
            acc_names=f"{a[0]}..{a[-1]}",
        )


def unit_rule(raw: FloatArray, sensor: SensorColumns, rate: float, t0: float = 0.0) -> None:
    """The input rule of :mod:`magfree.inputs.plausibility` on one sensor's raw values
    ``(N, 12)`` at
    ``rate`` Hz, the first at ``t0`` s.

    The rule ``magfree track`` applies to a file (:func:`magfree.io.checks.screen_imu`: dead
    sensors refused, the unit judged on the bulk of the values; then the gyroscope against the
    accelerometer's gravity direction), strict as on the command line: a contradiction stops
    the stream with the flag to add. Samples beyond full scale are the tracker's dropouts
    (``HingeTracker.screen``), so the returned mask is not needed here (they are left out of
    the gyroscope's scale check).

    Raises
    ------
    ValueError
        For a dead sensor, or values that plainly have another unit (naming the source, the
        columns and the flag).
    """
    gyr, acc = raw[:, sensor.gyr], raw[:, sensor.acc]
    bad = checks.screen_imu(
        gyr,
        acc,
        (sensor.gyr_unit, sensor.acc_unit),
        sensor.source,
        (sensor.gyr_names, sensor.acc_names),
        True,
        lambda rows: f"t ≈ {t0 + rows[0] / rate:.3f} s ({rows.size} in all)",
    )
    gyr_si, acc_si = plausibility.as_dropouts(
        gyr * plausibility.GYR_UNITS[sensor.gyr_unit],
        acc * plausibility.ACC_UNITS[sensor.acc_unit],
        bad,
    )
    plausibility.check_gyro_scale(  # step 4, as track: slow motion in deg/s looks like rad/s
        gyr_si,
        acc_si,
        rate,
        f"{sensor.source}: gyroscope columns {sensor.gyr_names}",
        unit=sensor.gyr_unit,
        strict=True,
        flags=True,
    )


def _frozen(raw: FloatArray, sensor: SensorColumns) -> bool:
    """Whether one sensor's values in ``raw`` ``(N, 12)`` are all the same (a sensor that starts
    frozen is refused only if it stays so in the next block too)."""
    x = raw[:, sensor.gyr.start : sensor.acc.stop]
    x = x[np.isfinite(x).all(axis=1)]
    return len(x) > 1 and bool((x == x[0]).all())


class UnitJudge:
    """The unit rule on a stream: judged on the first ``JUDGE_FIRST`` s, re-judged on every later
    block of ``JUDGE_BLOCK`` s (a recording that starts at rest shows deg/s only once it moves).

    Parameters
    ----------
    rate : float
        Hz.
    sensors : list of SensorColumns
        Both sensors.
    """

    def __init__(self, rate: float, sensors: list[SensorColumns]) -> None:
        self.sensors = sensors
        self.rate = rate
        self._first = max(2, round(JUDGE_FIRST * rate))
        self._block = max(2, round(JUDGE_BLOCK * rate))
        self._buf = np.empty((max(self._first, self._block), 12))
        self._size = self._first
        self._k = 0
        self._t0 = math.nan
        self._said: set[str] = set()

    def add(self, t: float, raw: list[float]) -> None:
        """Keep one sample's raw values ``(12,)`` at time ``t`` (s); judge when a block is full."""
        if self._k == 0:
            self._t0 = t
        self._buf[self._k] = raw
        self._k += 1
        if self._k == self._size:
            self._judge(t)
            self._size = self._block
            self._k = 0

    def finish(self, t: float) -> None:
        """Judge the samples kept since the last judgement (at the end of the stream)."""
        if self._k:
            self._judge(t, final=True)
            self._k = 0

    def _judge(self, t: float, final: bool = False) -> None:
        raw = self._buf[: self._k]
        first = self._size == self._first
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            try:
                for s in self.sensors:
                    if first and not final and _frozen(raw, s):
                        continue  # as track, which judges the whole file: wait for the next
                    unit_rule(raw, s, self.rate, self._t0)
            except ValueError as exc:
                raise ValueError(
                    f"{exc} [judged on the samples of t = {self._t0:.3f}–{t:.3f} s]"
                ) from None
        for w in seen:  # each kind of warning once per stream, not once per block
            key = str(w.message).split(" have ")[0]
            if key not in self._said:
                self._said.add(key)
                checks.warn(str(w.message))


class Events:
    """What the tracker is doing, one line per event (to ``notify``), not one per sample."""

    def __init__(self, tracker: HingeTracker, notify: Notify) -> None:
        self.tr = tracker
        self.notify = notify
        self.estimating = tracker.axes_converged is False
        self._axes = None
        self._last_note = -math.inf
        self._low_since: float | None = None
        self._low_n = 0
        self._low_rest = 0
        self._low_obs = 0.0
        self._low_said = False
        self._drop: tuple[float, int] | None = None  # start time and samples of a dropout
        self._drop_said = False  # it was warned about already (a gap in the timestamps)
        self.bridged = 0  # dropouts short enough to be bridged
        self.long_dropouts = 0
        self.finite_outputs = 0
        if self.estimating:
            notify(
                "estimating the hinge axes from the motion: the output is NaN until they "
                "have converged (move the joint through its range)"
            )

    def sample(self, t: float, missing: bool, rate: float) -> None:
        """After one sample at ``t`` s; ``missing``: its input had a NaN value."""
        tr = self.tr
        if tr.axes is not self._axes:
            self._new_axes(t)
        if missing:
            self.missing(t, 1)
        elif self._drop is not None:
            self._end_dropout(t, rate)
        if tr.quat_rel[0] == tr.quat_rel[0]:  # not NaN
            self.finite_outputs += 1
        rating = tr.rating
        if rating < LOW_RATING:
            if self._low_since is None:
                self._low_since, self._low_n, self._low_rest, self._low_obs = t, 0, 0, 0.0
            self._low_n += 1
            self._low_rest += tr.rest
            obs = tr.observability
            self._low_obs += obs if obs == obs else 0.0
            if not self._low_said and t - self._low_since >= LOW_RATING_MIN:
                self._low_said = True
                self.notify(
                    f"t = {t:.2f} s: heading offset not observable since t = "
                    f"{self._low_since:.2f} s ({self._reason()}): held, rating {rating:.2f}"
                )
        elif self._low_since is not None:  # rating fine again, or NaN (no axes, dropout)
            if self._low_said and rating == rating:
                self.notify(
                    f"t = {t:.2f} s: heading offset observable again (rating {rating:.2f}); "
                    + describe_phases([(self._low_since, t, self._reason())])
                )
            self._low_since, self._low_said = None, False

    def missing(self, t: float, m: int, said: bool = False) -> None:
        """``m`` samples from ``t`` s had no values (a dropout); ``said``: already warned."""
        start, n = self._drop if self._drop is not None else (t, 0)
        self._drop = (start, n + m)
        self._drop_said |= said

    def _reason(self) -> str:
        if self._low_rest > 0.5 * self._low_n:
            return "both sensors at rest"
        if self._low_obs < 0.25 * self._low_n:
            return "hinge axis near vertical"
        return "little information about the heading"

    def _new_axes(self, t: float) -> None:
        tr, old = self.tr, self._axes
        self._axes = ax = tr.axes
        if ax is None:
            return
        converged = tr.axes_converged and np.allclose(tr.axis1, ax.axis1)
        axes = f"axis1 {_vec(ax.axis1)} (S1), axis2 {_vec(ax.axis2)} (S2)"
        if converged and self.estimating:
            self.estimating = False
            self.notify(
                f"t = {t:.2f} s: hinge axes converged: {axes}, certainty {ax.certainty:.2f}; "
                "tracking"
            )
        elif converged and old is not None and _angle_deg(old.axis1, ax.axis1) > 1.0:
            self.notify(f"t = {t:.2f} s: hinge axes refined: {axes}, certainty {ax.certainty:.2f}")
        elif self.estimating and t - self._last_note >= 20.0:
            self._last_note = t
            self.notify(f"t = {t:.2f} s: hinge axes not converged yet: {tr.axes_status()}")

    def _end_dropout(self, t: float, rate: float) -> None:
        assert self._drop is not None
        start, n = self._drop
        said, self._drop, self._drop_said = self._drop_said, None, False
        if n <= self.tr.settings.max_bridge_gap * rate:
            self.bridged += 1
            return
        self.long_dropouts += 1
        if not said:
            self.notify(
                f"t = {t:.2f} s: dropout t = {start:.3f}–{t:.3f} s ({n} samples): no output "
                "there; the fusion and the heading estimate started anew"
            )


def _angles(tr: HingeTracker) -> tuple[float, ...]:
    """The joint angle of the latest sample, or a two-axis joint's (α, β), rad."""
    angles = tr.joint_angles
    return (tr.joint_angle,) if angles is None else (float(angles[0]), float(angles[1]))


def _vec(v) -> str:
    return ",".join(f"{c:.4f}" for c in v)


def _angle_deg(a, b) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(a, b))))))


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

    def push(self, t: float | None, raw: list[float], where: str = "") -> list[Row]:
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
        q = self.tr.update(si[0:3], si[3:6], si[6:9], si[9:12])
        self.k += 1
        tr = self.tr
        self.events.sample(t, missing, self.rate)
        rows.append((t, *_angles(tr), tr.heading_offset, tr.rating, q[0], q[1], q[2], q[3]))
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
            q = tr.update_batch(nan, nan, nan, nan)
            c = tr.last_chunk
            for j in range(m):  # the rows of the gap: a user expects one each
                angles = c.joint_angle[j : j + 1] if c.joint_angles is None else c.joint_angles[j]
                rows.append(
                    (
                        float(times[j]),
                        *angles.tolist(),
                        float(c.heading_offset[j]),
                        float(c.rating[j]),
                        *q[j].tolist(),
                    )
                )
            self.events.missing(float(times[0]), m, said=True)
        else:
            self.events.missing(float(times[0]), 0, said=True)
            for j in range(m):
                q = tr.update(nan3, nan3, nan3, nan3)
                self.events.sample(float(times[j]), True, self.rate)
                rows.append(
                    (float(times[j]), *_angles(tr), tr.heading_offset, tr.rating, *q.tolist())
                )
        self.k += m
        return rows

    def finish(self) -> None:
        """At the end of the stream: the last judgement and a summary of what was done.

        Raises
        ------
        ValueError
            When the units contradict the data, or when the stream gave no output at all.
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
