"""One time base for two sensors: checks, gaps, jitter, overlap and resampling.

Policy (every step that changes the samples is announced with a :class:`~.checks.DataWarning`):

- **Without time columns** both sensors are taken as sampled at the same instants from the same
  start at ``rate`` Hz; if one has more samples, the extra ones at the end are not used.
- **With time columns** in both files, the time base is sensor 1's:

  - times must be finite and strictly increasing (else a ``ValueError`` naming the line);
  - the sample interval is the median interval; samples within 5 % of a regular grid keep their
    values and times, and missing samples (an interval of 1.5 intervals or more) become NaN rows,
    not interpolated values;
  - timestamps that jitter by more than 5 % of the interval are resampled (linear interpolation)
    onto a regular grid from sensor 1's first sample (intervals of 2.5 sample intervals or more
    are gaps there, left NaN);
  - sensor 2 is used where it overlaps sensor 1 and, unless its samples are at the same instants,
    linearly interpolated onto sensor 1's time base (its own gaps stay NaN);
  - a ``rate`` given as well must agree with the time column within 1 %;
  - the time unit is checked as the gyroscope and accelerometer units are: a median interval
    that gives a rate outside 1 Hz–20 kHz (no IMU samples so) stops with the ``--time-unit``
    to add, and so does a ``rate`` that the time column matches only in another unit;
    without time columns, a ``rate`` (given or stated) outside that range stops too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..inputs.dropouts import runs
from .checks import warn
from .imu import TIME_UNITS, ImuData

FloatArray = NDArray[np.float64]

JITTER = 0.05  # fraction of the sample interval tolerated as "the same instant"
GAP = 1.5  # an interval of this many sample intervals or more is a gap
JITTER_GAP = 2.5  # the same for timestamps that jitter
RATE_TOLERANCE = 0.01
PLAUSIBLE_RATE = (1.0, 20000.0)  # Hz: the sampling rates of IMUs


@dataclass(frozen=True)
class Aligned:
    """Both sensors on one time base, SI units.

    Attributes
    ----------
    t : (N,) array
        Sample times, s (sensor 1's; from 0 without time columns).
    rate : float
        Sampling rate, Hz.
    gyr1, acc1, gyr2, acc2 : (N, 3) arrays
        Gyroscopes (rad/s) and accelerometers (m/s²), NaN where a sample is missing.
    mag1, mag2 : (N, 3) arrays or None
        Magnetometers (unit of the file), when both sensors have them.
    source1, source2 : str
        Where each sensor's data came from.
    times1 : (M,) array
        Time of each row of sensor 1's file, s: places data given per row of that file (a truth
        file without time column) on ``t``.
    check_units : bool
        Whether the plausibility judgement applies (False: ``--no-unit-check``); tracking
        follows it (``Settings.check_units``).
    """

    t: FloatArray
    rate: float
    gyr1: FloatArray
    acc1: FloatArray
    gyr2: FloatArray
    acc2: FloatArray
    mag1: FloatArray | None
    mag2: FloatArray | None
    source1: str
    source2: str
    times1: FloatArray
    check_units: bool = True

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.t)


def _signals(imu: ImuData) -> list[FloatArray]:
    """The arrays of a sensor that go onto the time base: gyr, acc (and mag)."""
    return [imu.gyr, imu.acc] + ([imu.mag] if imu.mag is not None else [])


def _unpack(sig: list[FloatArray]) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    gyr, acc = (np.ascontiguousarray(x) for x in sig[:2])
    mag = np.ascontiguousarray(sig[2]) if len(sig) > 2 else None
    return gyr, acc, mag


def check_times(imu: ImuData) -> FloatArray:
    """The time column of ``imu``, checked: finite and strictly increasing.

    Raises
    ------
    ValueError
        Naming the file, the time column and the first offending line.
    """
    t = imu.t
    assert t is not None
    name = imu.columns_of("t")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValueError(f"{imu.source}: time column {name} is missing or NaN at {imu.where(bad)}")
    if len(t) < 2:
        raise ValueError(f"{imu.source}: needs at least 2 samples, has {len(t)}")
    d = np.diff(t)
    back = np.flatnonzero(d <= 0)
    if back.size:
        i = int(back[0])
        what = "repeats" if d[i] == 0 else "goes backwards"
        raise ValueError(
            f"{imu.source}: time column {name} {what} at {imu.where(np.array([i + 1]))} "
            f"(t = {t[i]:.6g} s, then {t[i + 1]:.6g} s); {back.size} such step(s) in all"
        )
    return t


def time_unit_for(dt: float, read_in: str, rate: float | None = None) -> str | None:
    """The time unit in which a median interval ``dt`` (s, as read in the unit ``read_in``)
    gives ``rate`` (within 1 %) or, without one, a plausible rate nearest 100 Hz; None if
    there is none or it is ``read_in``."""
    raw = dt / TIME_UNITS.get(read_in, 1.0)  # the interval in the file's own numbers
    fits = []
    for unit, factor in TIME_UNITS.items():
        r = 1.0 / (raw * factor)
        if rate is not None:
            if abs(rate / r - 1.0) <= RATE_TOLERANCE:
                fits.append((0.0, unit))
        elif PLAUSIBLE_RATE[0] <= r <= PLAUSIBLE_RATE[1]:
            fits.append((abs(np.log10(r / 100.0)), unit))
    best = min(fits, default=None)
    return None if best is None or best[1] == read_in else best[1]


def check_time_unit(imu: ImuData, t: FloatArray, rate: float | None) -> None:
    """Stop when the time column ``t`` (s) plainly has another unit than it was read in.

    Raises
    ------
    ValueError
        When the median interval gives a rate outside ``PLAUSIBLE_RATE``, or when ``rate`` (Hz)
        contradicts it but fits another unit; the message names the ``--time-unit`` to add.
    """
    dt = float(np.median(np.diff(t)))
    file_rate = 1.0 / dt
    name = imu.columns_of("t")
    read = f"read in {imu.time_unit}"
    if rate is not None and abs(rate * dt - 1.0) > RATE_TOLERANCE:
        unit = time_unit_for(dt, imu.time_unit, rate)
        if unit is not None:
            raise ValueError(
                f"{imu.source}: --rate {rate:g} Hz contradicts time column {name} {read} "
                f"({file_rate:.6g} Hz) but fits it in {unit}: add --time-unit {unit}"
            )
    if not PLAUSIBLE_RATE[0] <= file_rate <= PLAUSIBLE_RATE[1]:
        unit = time_unit_for(dt, imu.time_unit)
        todo = (
            f"the times look like {unit}: add --time-unit {unit} (it applies to every input "
            f"file; or write the unit in this file's header, e.g. 't [{unit}]')"
            if unit is not None
            else "check the time column, or give --no-time --rate HZ"
        )
        raise ValueError(
            f"{imu.source}: time column {name} {read} has a median interval of {dt:.4g} s "
            f"({file_rate:.6g} Hz), implausible for an IMU ({PLAUSIBLE_RATE[0]:g} Hz–"
            f"{PLAUSIBLE_RATE[1] / 1000:g} kHz): {todo}"
        )


def interpolate(
    t_dst: FloatArray, t_src: FloatArray, values: FloatArray, max_interval: float
) -> FloatArray:
    """Linear interpolation of ``values`` ``(M, C)`` at ``t_src`` onto ``t_dst`` ``(N,)``.

    Points of ``t_dst`` outside ``t_src``, or between two source samples more than
    ``max_interval`` s apart (a gap), are NaN; NaN source values spread to their intervals.
    """
    out = np.empty((len(t_dst), values.shape[1]))
    for j in range(values.shape[1]):  # a few columns; each np.interp is vectorised over samples
        out[:, j] = np.interp(t_dst, t_src, values[:, j], left=np.nan, right=np.nan)
    i = np.clip(np.searchsorted(t_src, t_dst, side="right") - 1, 0, len(t_src) - 2)
    span = t_src[i + 1] - t_src[i]
    exact = np.isclose(t_dst, t_src[i]) | np.isclose(t_dst, t_src[i + 1])
    out[(span > max_interval) & ~exact] = np.nan
    return out


@dataclass(frozen=True)
class _Grid:
    t: FloatArray  # (N,) regular sample times, s
    dt: float
    signals: list[FloatArray]  # sensor 1's arrays on the grid, (N, 3) each


def _grid_of_sensor1(imu: ImuData, t1: FloatArray) -> _Grid:
    sig = _signals(imu)
    dt0 = float(np.median(np.diff(t1)))
    k = np.rint((t1 - t1[0]) / dt0).astype(np.int64)
    dt = (t1[-1] - t1[0]) / k[-1] if k[-1] > 0 else dt0
    k = np.rint((t1 - t1[0]) / dt).astype(np.int64)
    resid = np.abs(t1 - (t1[0] + k * dt))
    if np.all(np.diff(k) > 0) and float(resid.max()) <= JITTER * dt:
        n = int(k[-1]) + 1
        if n == len(t1):  # regular, nothing missing: the file's samples as they are
            return _Grid(t1, dt, sig)
        grid = t1[0] + np.arange(n) * dt
        grid[k] = t1  # the file's own times where it has samples
        out = [np.full((n, a.shape[1]), np.nan) for a in sig]
        for o, a in zip(out, sig, strict=True):
            o[k] = a
        if n > len(t1):
            missing = np.ones(n, dtype=bool)
            missing[k] = False
            starts, stops = runs(missing)
            longest = int((stops - starts).max())
            warn(
                f"{imu.source}: {n - len(t1)} sample(s) missing in the time column "
                f"({len(starts)} gap(s), longest {longest * dt:.3g} s, first at "
                f"t = {grid[starts[0]]:.6g} s): those rows are NaN in the output"
            )
        return _Grid(grid, dt, out)
    # the interval: mean of the intervals that are not gaps (their sum telescopes: precise)
    d = np.diff(t1)
    ok = d < JITTER_GAP * dt0
    dt0 = float(d[ok].sum() / ok.sum())
    jitter = float(np.max(np.abs(np.diff(t1) - dt0)))
    n = int(np.floor((t1[-1] - t1[0]) / dt0 + 1e-9)) + 1
    grid = t1[0] + np.arange(n) * dt0
    warn(
        f"{imu.source}: the sample times jitter by up to {jitter * 1e3:.3g} ms "
        f"({100 * jitter / dt0:.0f} % of the {dt0 * 1e3:.4g} ms interval): resampled onto a "
        f"regular {1 / dt0:.6g} Hz grid from t = {t1[0]:.6g} s by linear interpolation"
    )
    return _Grid(grid, dt0, [interpolate(grid, t1, a, JITTER_GAP * dt0) for a in sig])


def _align_by_time(imu1: ImuData, imu2: ImuData, rate: float | None, check_units: bool) -> Aligned:
    t1 = check_times(imu1)
    t2 = check_times(imu2)
    if check_units:
        check_time_unit(imu1, t1, rate)
        check_time_unit(imu2, t2, None)
    g = _grid_of_sensor1(imu1, t1)
    file_rate = float(f"{1.0 / g.dt:.9g}")  # 100 Hz, not 100.00000000000001
    if rate is not None and abs(rate * g.dt - 1.0) > RATE_TOLERANCE:
        raise ValueError(
            f"--rate {rate:g} Hz contradicts the time column of {imu1.source} "
            f"({file_rate:.6g} Hz): leave out --rate, or give --no-time to ignore the time columns"
        )
    lo, hi = max(g.t[0], t2[0]), min(g.t[-1], t2[-1])
    if hi <= lo:
        raise ValueError(
            f"{imu1.source} (t = {t1[0]:.6g}–{t1[-1]:.6g} s) and {imu2.source} "
            f"(t = {t2[0]:.6g}–{t2[-1]:.6g} s) have no time in common"
        )
    eps = 1e-6 * g.dt
    a = int(np.searchsorted(g.t, lo - eps))
    b = int(np.searchsorted(g.t, hi + eps, side="right"))
    t = g.t[a:b]
    sig1 = [x[a:b] for x in g.signals]
    if b - a < len(g.t) or t2[0] < lo - eps or t2[-1] > hi + eps:
        warn(
            f"{imu1.source} runs t = {t1[0]:.6g}–{t1[-1]:.6g} s, {imu2.source} "
            f"t = {t2[0]:.6g}–{t2[-1]:.6g} s: using the overlap, t = {t[0]:.6g}–{t[-1]:.6g} s "
            f"({len(t)} samples)"
        )
    dt2 = float(np.median(np.diff(t2)))
    first = int(np.searchsorted(t2, t[0] - eps))
    same = first + len(t) <= len(t2) and np.all(
        np.abs(t2[first : first + len(t)] - t) <= JITTER * g.dt
    )
    if same:
        sig2 = [x[first : first + len(t)] for x in _signals(imu2)]
    else:
        sig2 = [interpolate(t, t2, x, GAP * dt2) for x in _signals(imu2)]
        warn(
            f"{imu2.source} ({1 / dt2:.6g} Hz) resampled onto the time base of {imu1.source} "
            f"({file_rate:.6g} Hz) by linear interpolation"
        )
    return _make(imu1, imu2, t, file_rate, sig1, sig2, t1)


def _align_by_rate(imu1: ImuData, imu2: ImuData, rate: float | None, check_units: bool) -> Aligned:
    stated = {r for r in (imu1.rate, imu2.rate) if r is not None}
    where = "--rate"
    if rate is None:
        if len(stated) > 1:
            raise ValueError(
                f"{imu1.source} and {imu2.source} state different sampling rates "
                f"({imu1.rate:g} and {imu2.rate:g} Hz); give --rate"
            )
        if not stated:
            raise ValueError(f"{imu1.source} has no time column and no stated rate: give --rate HZ")
        rate = stated.pop()
        where = f"the rate stated in {imu1.source if imu1.rate is not None else imu2.source}"
    if check_units and not PLAUSIBLE_RATE[0] <= rate <= PLAUSIBLE_RATE[1]:
        raise ValueError(
            f"{where}: {rate:g} Hz is implausible for an IMU ({PLAUSIBLE_RATE[0]:g} Hz–"
            f"{PLAUSIBLE_RATE[1] / 1000:g} kHz); give the rate in Hz (or --no-unit-check)"
        )
    n = min(imu1.n, imu2.n)
    if imu1.n != imu2.n:
        longer = imu1 if imu1.n > imu2.n else imu2
        warn(
            f"{imu1.source} has {imu1.n} samples, {imu2.source} {imu2.n}: using the first {n} "
            f"of each ({n / rate:.6g} s); the last {abs(imu1.n - imu2.n)} of {longer.source} "
            "are not used"
        )
    t = np.arange(n) / rate
    times1 = np.arange(imu1.n) / rate
    sig1 = [x[:n] for x in _signals(imu1)]
    sig2 = [x[:n] for x in _signals(imu2)]
    return _make(imu1, imu2, t, rate, sig1, sig2, times1)


def _make(imu1, imu2, t, rate, sig1, sig2, times1) -> Aligned:
    has_mag = imu1.mag is not None and imu2.mag is not None
    g1, a1, m1 = _unpack(sig1)
    g2, a2, m2 = _unpack(sig2)
    return Aligned(
        t=np.ascontiguousarray(t, dtype=np.float64),
        rate=float(rate),
        gyr1=g1,
        acc1=a1,
        gyr2=g2,
        acc2=a2,
        mag1=m1 if has_mag else None,
        mag2=m2 if has_mag else None,
        source1=imu1.source,
        source2=imu2.source,
        times1=np.asarray(times1, dtype=np.float64),
    )


def align(
    imu1: ImuData,
    imu2: ImuData,
    rate: float | None = None,
    use_time: bool = True,
    check_units: bool = True,
) -> Aligned:
    """Bring two sensors onto one time base (see the module docstring for the policy).

    Parameters
    ----------
    imu1, imu2 : ImuData
        The two sensors; sensor 1's time base is the output's.
    rate : float, optional
        Sampling rate, Hz: needed without time columns (unless the files state it).
    use_time : bool
        Use the time columns; False ignores them and relies on ``rate``.
    check_units : bool
        Check the time columns' unit (:func:`check_time_unit`; ``--no-unit-check`` turns it
        off).

    Returns
    -------
    Aligned

    Raises
    ------
    ValueError
        For bad time columns, no overlap, a missing or contradicting rate.
    """
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"--rate: must be a positive number of Hz, got {rate!r}")
    has1, has2 = imu1.t is not None, imu2.t is not None
    if use_time and has1 and has2:
        return _align_by_time(imu1, imu2, rate, check_units)
    if use_time and has1 != has2:
        with_t, without = (imu1, imu2) if has1 else (imu2, imu1)
        raise ValueError(
            f"{with_t.source} has a time column but {without.source} has none: give both one, "
            "or --no-time --rate HZ to use neither"
        )
    if not use_time and (has1 or has2) and rate is None:
        raise ValueError("--no-time needs --rate HZ")
    return _align_by_rate(imu1, imu2, rate, check_units)
