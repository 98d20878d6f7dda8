"""The unit rule on a live stream: the rule ``magfree track`` applies to a file, on the columns
of each sensor (:class:`~magfree.io.imu.SensorColumns`), judged on the first seconds and on each
later block (:class:`UnitJudge`)."""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import NDArray

from ..inputs import plausibility
from ..io import checks
from ..io.imu import SensorColumns

FloatArray = NDArray[np.float64]

JUDGE_FIRST = 2.0  # s: the units are judged on the first seconds ...
JUDGE_BLOCK = 10.0  # s: ... and re-judged on each later block of this length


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
    """Whether one of a sensor's channels in ``raw`` ``(N, 12)`` keeps one value (a sensor that
    starts frozen, or with a dead gyroscope, accelerometer or axis, is refused only if it stays
    so in the next block too)."""
    x = raw[:, sensor.gyr.start : sensor.acc.stop]
    x = x[np.isfinite(x).all(axis=1)]
    return len(x) > 1 and bool((x == x[0]).all(axis=0).any())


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
        self._alive: set[str] = set()  # sensors judged on a block that was not frozen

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
                    frozen = _frozen(raw, s)
                    if frozen and (s.source in self._alive or (first and not final)):
                        # a sensor that starts frozen: as track, which judges the whole file,
                        # wait for the next block; one that froze later: its repeats are the
                        # tracker's dropouts (HingeTracker.screen), it may come back
                        continue
                    unit_rule(raw, s, self.rate, self._t0)
                    if not frozen:
                        self._alive.add(s.source)
            except ValueError as exc:
                raise ValueError(
                    f"{exc} [judged on the samples of t = {self._t0:.3f}–{t:.3f} s]"
                ) from None
        for w in seen:  # each kind of warning once per stream, not once per block
            key = str(w.message).split(" have ")[0]
            if key not in self._said:
                self._said.add(key)
                checks.warn(str(w.message))
