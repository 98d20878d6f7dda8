"""IMU data from generic CSV files: one file per sensor, or one with ``imu1_``/``imu2_`` columns.

Columns are found by name (:mod:`magfree.io.columns`), converted to SI units (rad/s, m/s², s) and
checked (:mod:`magfree.io.checks`). Rows with missing values stay, as NaN, and are reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..inputs.plausibility import ACC_UNITS, GYR_UNITS
from . import checks, columns, exports
from .table import Table, read_table

FloatArray = NDArray[np.float64]

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
_FACTORS = {"gyr": GYR_UNITS, "acc": ACC_UNITS, "t": TIME_UNITS}
_DEFAULT_UNIT = {"gyr": "rad/s", "acc": "m/s^2", "t": "s"}
_FLAG = {"gyr": "--gyr-unit", "acc": "--acc-unit", "t": "--time-unit"}
_WHAT = {"gyr": "gyroscope", "acc": "accelerometer", "mag": "magnetometer"}


@dataclass(frozen=True)
class Units:
    """Units of the input columns; None: the unit written in the header, else the SI default.

    Attributes
    ----------
    gyr : {"rad/s", "deg/s"} or None
    acc : {"m/s^2", "g", "mg"} or None
    time : {"s", "ms", "us", "ns"} or None
    check : bool
        Stop when the numbers plainly contradict the unit (see :mod:`magfree.io.checks`).
    """

    gyr: str | None = None
    acc: str | None = None
    time: str | None = None
    check: bool = True

    def __post_init__(self) -> None:
        for q, value in (("gyr", self.gyr), ("acc", self.acc), ("t", self.time)):
            if value is not None and value not in _FACTORS[q]:
                known = ", ".join(_FACTORS[q])
                raise ValueError(f"{_FLAG[q]}: unknown unit {value!r} (known: {known})")

    def given(self, quantity: str) -> str | None:
        """The unit given for ``"gyr"``, ``"acc"`` or ``"t"`` (None if not given)."""
        return {"gyr": self.gyr, "acc": self.acc, "t": self.time}[quantity]


@dataclass(frozen=True)
class ImuData:
    """The signals of one IMU, in SI units, one row per row of the file.

    Attributes
    ----------
    source : str
        Where the data came from, for messages: the file, with the column prefix if any.
    t : (N,) array or None
        Sample times from the file's time column, s (None without one).
    gyr : (N, 3) array
        Gyroscope, rad/s, in the sensor frame.
    acc : (N, 3) array
        Accelerometer, m/s², in the sensor frame.
    mag : (N, 3) array or None
        Magnetometer, unit of the file (not converted), or None.
    rate : float or None
        Sampling rate stated in the file (a ``# sampling frequency`` comment), Hz.
    names : dict of str to list of str
        The header names used per quantity (``"gyr"``, ``"acc"``, ``"mag"``, ``"t"``).
    table : Table or None
        The table read, to describe rows in messages.
    time_unit : str
        The unit the time column was read in (``"s"``, ``"ms"``, ...), for messages.
    gyr_unit : str
        The unit the gyroscope columns were read in; ``gyr_unit_from_header``: the header
        said so (for messages).
    untrusted : (N,) bool array or None
        Rows made NaN because their values were no measurement (beyond full scale, glitches);
        already reported.
    """

    source: str
    t: FloatArray | None
    gyr: FloatArray
    acc: FloatArray
    mag: FloatArray | None
    rate: float | None
    names: dict[str, list[str]] = field(default_factory=dict)
    table: Table | None = field(default=None, repr=False)
    time_unit: str = "s"
    untrusted: NDArray[np.bool_] | None = field(default=None, repr=False)
    gyr_unit: str = "rad/s"
    gyr_unit_from_header: bool = False

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.gyr)

    def where(self, rows: NDArray[np.intp]) -> str:
        """Description of sample indices ``rows`` (sorted) as lines of the file."""
        if self.table is not None:
            return self.table.where(rows)
        rows = np.asarray(rows)
        if rows.size == 0:
            return "no samples"
        lo, hi = int(rows[0]), int(rows[-1])
        return f"sample {lo}" if lo == hi else f"samples {lo}–{hi}"

    def columns_of(self, quantity: str) -> str:
        """``"Gyr_X..Gyr_Z"``: the header names of a quantity, for messages."""
        names = self.names.get(quantity, [])
        return f"{names[0]}..{names[-1]}" if len(names) > 1 else "".join(names)


@dataclass
class _Found:
    index: dict[str, list[int | None]] = field(default_factory=dict)
    unit: dict[str, list[str | None]] = field(default_factory=dict)
    time: int | None = None
    time_unit: str | None = None


def _find_columns(table: Table, sensor: int | None) -> _Found:
    found = _Found(
        index={q: [None, None, None] for q in columns.VECTOR_PREFIXES},
        unit={q: [None, None, None] for q in columns.VECTOR_PREFIXES},
    )
    times: dict[bool, list[tuple[int, str]]] = {True: [], False: []}  # own / shared
    for i, name in enumerate(table.names):
        parsed = columns.parse_name(name)
        prefix, key = columns.strip_sensor_prefix(parsed.key)
        if prefix is not None and prefix != sensor:
            continue
        time_unit = columns.time_column(key)
        if time_unit is not None:
            times[prefix == sensor].append((i, parsed.unit or time_unit))
            continue
        if sensor is not None and prefix is None:
            continue  # in a two-sensor file only the time column may be shared
        comp = columns.vector_component(key)
        if comp is None:
            continue
        quantity, axis, suffix_unit = comp
        if found.index[quantity][axis] is not None:
            other = table.names[found.index[quantity][axis]]
            raise ValueError(
                f"{table.path}: columns {other!r} and {name!r} both name {quantity}_{'xyz'[axis]}"
            )
        found.index[quantity][axis] = i
        found.unit[quantity][axis] = parsed.unit or suffix_unit
    candidates = times[True] or times[False]
    if len(candidates) > 1:
        a, b = (table.names[c[0]] for c in candidates[:2])
        raise ValueError(f"{table.path}: columns {a!r} and {b!r} are both time columns")
    if candidates:
        found.time, found.time_unit = candidates[0]
    return found


def _missing_message(table: Table, sensor: int | None, quantity: str, axis: int) -> str:
    fmt = exports.describe_format(getattr(table, "format", None))
    return columns.missing_message(table.path, table.names, sensor, quantity, axis, fmt)


def _unit_of(table: Table, quantity: str, header_units: list[str | None], given: str | None) -> str:
    written = {u for u in header_units if u is not None}
    if len(written) > 1:
        raise ValueError(f"{table.path}: the {_WHAT[quantity]} columns have different units")
    header = next(iter(written), None)
    if header is not None and header not in _FACTORS[quantity]:
        raise ValueError(f"{table.path}: unit {header!r} is not a {_WHAT[quantity]} unit")
    if given is not None and header is not None and given != header:
        raise ValueError(
            f"{table.path}: the header says the {_WHAT[quantity]} is in {header} but "
            f"{_FLAG[quantity]} {given} was given"
        )
    return given or header or _DEFAULT_UNIT[quantity]


@dataclass(frozen=True)
class ColumnMap:
    """Where one sensor's signals are in a table's columns, and the factors to SI units.

    Attributes
    ----------
    gyr, acc : list of 3 int
        Column indices of x, y, z.
    gyr_factor, acc_factor : float
        Multiply the column values by these to get rad/s and m/s².
    time : int or None
        Column index of the time, if any; ``time_factor`` converts it to s.
    gyr_unit, acc_unit : str
        The units the columns are taken to be in.
    """

    gyr: list[int]
    acc: list[int]
    gyr_factor: float
    acc_factor: float
    time: int | None
    time_factor: float
    gyr_unit: str
    acc_unit: str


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


def column_map(table: Table, units: Units, sensor: int | None = None) -> ColumnMap:
    """Find one sensor's columns in ``table`` (only its header is needed) and their units.

    Raises
    ------
    ValueError
        For missing or duplicated columns or contradicting units, naming the file and column.
    """
    found = _find_columns(table, sensor)
    idx: dict[str, list[int]] = {}
    unit: dict[str, str] = {}
    for quantity in ("gyr", "acc"):
        for axis, i in enumerate(found.index[quantity]):
            if i is None:
                raise ValueError(_missing_message(table, sensor, quantity, axis))
        idx[quantity] = [int(i) for i in found.index[quantity]]  # type: ignore[arg-type]
        unit[quantity] = _unit_of(table, quantity, found.unit[quantity], units.given(quantity))
    t_unit = units.time or found.time_unit or "s"
    return ColumnMap(
        gyr=idx["gyr"],
        acc=idx["acc"],
        gyr_factor=GYR_UNITS[unit["gyr"]],
        acc_factor=ACC_UNITS[unit["acc"]],
        time=found.time,
        time_factor=TIME_UNITS[t_unit],
        gyr_unit=unit["gyr"],
        acc_unit=unit["acc"],
    )


def imu_from_table(table: Table, units: Units, sensor: int | None = None) -> ImuData:
    """The IMU signals of ``table``, converted to SI and checked.

    Parameters
    ----------
    table : Table
        A CSV table with gyroscope and accelerometer columns (and optionally magnetometer and
        time columns).
    units : Units
        Units given on the command line.
    sensor : {1, 2} or None
        Read the columns prefixed ``imu{sensor}_`` of a two-sensor file; None: unprefixed.

    Raises
    ------
    ValueError
        For missing or duplicated columns, contradicting units, or bad time values.
    """
    found = _find_columns(table, sensor)
    source = f"{table.path}" + (f" (imu{sensor}_ columns)" if sensor else "")
    names: dict[str, list[str]] = {}
    raw: dict[str, FloatArray] = {}
    unit: dict[str, str] = {}
    for quantity in ("gyr", "acc"):
        idx = found.index[quantity]
        for axis, i in enumerate(idx):
            if i is None:
                raise ValueError(_missing_message(table, sensor, quantity, axis))
        names[quantity] = [table.names[i] for i in idx]  # type: ignore[index]
        unit[quantity] = _unit_of(table, quantity, found.unit[quantity], units.given(quantity))
        raw[quantity] = table.data[:, idx]
    from_header = tuple(
        units.given(q) is None and any(u is not None for u in found.unit[q]) for q in ("gyr", "acc")
    )
    untrusted = checks.screen_imu(
        raw["gyr"],
        raw["acc"],
        (unit["gyr"], unit["acc"]),
        source,
        tuple(f"{names[q][0]}..{names[q][-1]}" for q in ("gyr", "acc")),  # type: ignore[arg-type]
        units.check,
        table.where,
        from_header,  # type: ignore[arg-type]
    )
    arrays: dict[str, FloatArray] = {}
    for quantity in ("gyr", "acc"):
        factor = _FACTORS[quantity][unit[quantity]]
        with np.errstate(over="ignore"):  # only untrusted rows can overflow: made NaN below
            x = raw[quantity] * factor if factor != 1.0 else raw[quantity]
        if untrusted.any():
            x = np.array(x, copy=True)
            x[untrusted] = np.nan
        arrays[quantity] = x
    mag = None
    idx_mag = found.index["mag"]
    if any(i is not None for i in idx_mag):
        if any(i is None for i in idx_mag):
            axis = idx_mag.index(None)
            raise ValueError(_missing_message(table, sensor, "mag", axis))
        names["mag"] = [table.names[i] for i in idx_mag]  # type: ignore[index]
        mag = np.ascontiguousarray(table.data[:, idx_mag])
    t = None
    t_unit = units.time or found.time_unit or "s"
    if found.time is not None:
        names["t"] = [table.names[found.time]]
        if units.time and found.time_unit not in (None, "s", units.time):
            raise ValueError(
                f"{table.path}: the header says the time is in {found.time_unit} but "
                f"--time-unit {units.time} was given"
            )
        t = table.data[:, found.time] * TIME_UNITS[t_unit]
    rate = table.rate_comment()
    return ImuData(
        source=source,
        t=t,
        gyr=np.ascontiguousarray(arrays["gyr"]),
        acc=np.ascontiguousarray(arrays["acc"]),
        mag=mag,
        rate=rate,
        names=names,
        table=table,
        time_unit=t_unit,
        untrusted=untrusted if untrusted.any() else None,
        gyr_unit=unit["gyr"],
        gyr_unit_from_header=from_header[0],
    )


def read_imu_csv(path: str | Path, units: Units | None = None) -> ImuData:
    """Read one sensor's CSV file (columns ``gyr_x..z``, ``acc_x..z``, optional ``mag_*``, ``t``).

    See :func:`imu_from_table`.
    """
    return imu_from_table(read_table(path), units or Units())


def read_imu_pair_csv(path: str | Path, units: Units | None = None) -> tuple[ImuData, ImuData]:
    """Read a CSV file holding both sensors: ``imu1_gyr_x`` ... ``imu2_acc_z``, a shared ``t``.

    See :func:`imu_from_table`.
    """
    table = read_table(path)
    keys = [columns.strip_sensor_prefix(columns.parse_name(n).key)[0] for n in table.names]
    if 1 not in keys or 2 not in keys:
        raise ValueError(
            f"{table.path}: a single file needs columns of both sensors, prefixed imu1_ and "
            "imu2_ (e.g. imu1_gyr_x, imu2_acc_z); otherwise give two files"
        )
    units = units or Units()
    return imu_from_table(table, units, 1), imu_from_table(table, units, 2)


def has_sensor_prefixes(table: Table) -> bool:
    """Whether ``table`` has columns prefixed ``imu1_``/``imu2_`` (a two-sensor file)."""
    keys = {columns.strip_sensor_prefix(columns.parse_name(n).key)[0] for n in table.names}
    return {1, 2} <= keys
