"""Line-by-line CSV for live tracking: both sensors on one line, one output line per sample.

Input: a header line with the generic column names prefixed ``imu1_`` / ``imu2_`` (the
single-file format of :mod:`magfree.io.imu`, e.g. ``t,imu1_gyr_x,...,imu2_acc_z``), then one line
per sample. Output: ``t, joint_angle_deg, heading_offset_deg, rating, q_w, q_x, q_y, q_z`` per
sample (a two-axis joint's: ``angle1_deg, angle2_deg`` for the angle and the middle frame
``qmid_w..qmid_z`` after the quaternion, the columns of ``track --dof 2``), written and flushed
at once, so a sensor bridge can pipe into it. What is checked and
done with the samples is :class:`magfree.app.live.LiveTracker`'s (driven by
:mod:`magfree.app.livecmd`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .imu import ColumnMap, SensorColumns, Units, column_map
from .table import Table

_SEPARATORS = (",", ";", "\t")
SOURCE = "<stdin>"


@dataclass(frozen=True)
class StreamFormat:
    """How the lines of a stream are read: separator, both sensors' column maps, the names."""

    separator: str
    sensor1: ColumnMap
    sensor2: ColumnMap
    width: int
    names: tuple[str, ...] = ()

    @property
    def time(self) -> int | None:
        """Index of the time column (None without one)."""
        return self.sensor1.time

    @property
    def indices(self) -> list[int]:
        """The 12 columns of a sample: sensor 1 gyr, acc, sensor 2 gyr, acc."""
        return self.sensor1.gyr + self.sensor1.acc + self.sensor2.gyr + self.sensor2.acc

    @property
    def factors(self) -> list[float]:
        """Per value of a sample: the factor to rad/s or m/s²."""
        return [
            f for m in (self.sensor1, self.sensor2) for f in [m.gyr_factor] * 3 + [m.acc_factor] * 3
        ]

    def sensors(self) -> list[SensorColumns]:
        """Both sensors' columns, for the unit rule's messages."""
        names = list(self.names)
        return [
            SensorColumns.of(f"{SOURCE} (imu{k + 1}_ columns)", m, names, k)
            for k, m in enumerate((self.sensor1, self.sensor2))
        ]


def parse_header(line: str, units: Units) -> StreamFormat:
    """The stream's format from its header line.

    Raises
    ------
    ValueError
        When the header lacks a sensor's gyroscope or accelerometer columns, naming them.
    """
    text = line.strip()
    if not text:
        raise ValueError(f"{SOURCE}: the first line must be a header (it is empty)")
    sep = max(_SEPARATORS, key=text.count)
    names = [n.strip().strip("\"'") for n in text.split(sep)]
    table = Table(path=Path(SOURCE), names=names, data=np.empty((0, len(names))), first_line=2)
    return StreamFormat(
        sep, column_map(table, units, 1), column_map(table, units, 2), len(names), tuple(names)
    )


def _number(text: str) -> float:
    try:
        return float(text) if text.strip() else math.nan
    except ValueError:
        return math.nan


@dataclass(frozen=True)
class Line:
    """One input line read: its time (s, NaN if unreadable), 12 raw values, whether garbled."""

    number: int
    t: float
    raw: list[float]
    garbled: bool


def read_line(fmt: StreamFormat, text: str, number: int) -> Line:
    """The numbers of one line. A garbled line (not numbers, or the wrong number of fields)
    keeps its time when its time field is readable; its values are NaN (a dropout)."""
    parts = text.split(fmt.separator)
    time_col = fmt.time
    factor = fmt.sensor1.time_factor
    try:
        fields = [float(v) if v.strip() else math.nan for v in parts]
        garbled = len(fields) != fmt.width
    except ValueError:
        fields, garbled = [], True
    if not garbled:
        t = fields[time_col] * factor if time_col is not None else math.nan
        return Line(number, t, [fields[i] for i in fmt.indices], False)
    t = math.nan
    if time_col is not None and time_col < len(parts):
        t = _number(parts[time_col]) * factor
    return Line(number, t, [math.nan] * 12, True)


def read_lines(lines: Iterable[str], fmt: StreamFormat, first_line: int = 2) -> Iterator[Line]:
    """The non-blank lines of a stream, read (``first_line``: the number of the first one)."""
    for k, text in enumerate(lines):
        text = text.strip()
        if text:
            yield read_line(fmt, text, first_line + k)


def rate_from_lines(first: list[Line], time_unit_hint: bool = True) -> float:
    """The sampling rate, Hz, from the median interval of the first lines' times.

    Raises
    ------
    ValueError
        With fewer than 2 readable times, or an implausible rate (below 1 Hz: likely ms).
    """
    t = np.array([ln.t for ln in first if math.isfinite(ln.t)])
    d = np.diff(t)
    d = d[d > 0]
    if d.size == 0:
        raise ValueError(
            f"{SOURCE}: cannot find the rate from the time column (fewer than 2 increasing "
            "times in the first lines): give --rate HZ"
        )
    rate = float(f"{1.0 / float(np.median(d)):.9g}")
    if rate < 1.0 and time_unit_hint:
        raise ValueError(
            f"{SOURCE}: the time column gives {rate:.3g} Hz, no IMU's rate: is it in ms? "
            "give --time-unit ms (or --rate HZ with --no-time)"
        )
    return rate


ROW_2DOF = 13
"""The length of a two-axis joint's row: ``(t, α, β, δ, rating, q_w..q_z, qmid_w..qmid_z)``."""


def split_row(row: Sequence[float]) -> tuple[float, list[float], float, float, list[float], list]:
    """A row's parts: ``(t, angles, δ, rating, q, middle)``; ``middle`` (the middle frame
    ``q_S1_mid``, 4 values) is empty for a hinge's row ``(t, angle, δ, rating, q_w..q_z)``."""
    values = list(row)
    middle = values[-4:] if len(values) == ROW_2DOF else []
    if middle:
        values = values[:-4]
    t, *angles, delta, rating, w, x, y, z = values  # one angle, or a two-axis joint's two
    return t, angles, delta, rating, [w, x, y, z], middle


def format_row(row: Sequence[float]) -> str:
    """One output line (the columns of ``track``'s output, to its printed precision): a
    hinge's 8 values, or a two-axis joint's 13 (both angles and the middle frame,
    ``FILE_COLUMNS_2DOF``)."""
    t, angles, delta, rating, q, middle = split_row(row)
    return (
        f"{t:.6f},{','.join(f'{math.degrees(a):.4f}' for a in angles)},"
        f"{math.degrees(delta):.4f},{rating:.4f},{','.join(f'{c:.8f}' for c in q + middle)}"
    )
