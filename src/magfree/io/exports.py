"""Vendor exports read as tables: preamble lines, and what the vendor's layout says.

:func:`magfree.io.table.read_table` finds the header row after any preamble and asks this module
what the file is. Recognised layouts (each after the vendor's documented file layout):

- **Xsens MT Manager text export** (``.txt``): ``//`` preamble lines (``// Update Rate: 100.0Hz``,
  ``// Filter Profile: ...``), a tab-separated header ``PacketCounter, SampleTimeFine, Acc_X..,
  Gyr_X.., Mag_X..``. ``Acc`` in m/s², ``Gyr`` in rad/s; ``SampleTimeFine`` counts ticks of
  100 µs (10 kHz) and wraps at 2³²: it becomes the time column in s (unwrapped). Without
  ``SampleTimeFine`` values, the ``Update Rate`` line gives the rate.
- **Movella (Xsens) DOT CSV export**: a preamble (``sep=,``, ``DeviceTag:,<tag>``,
  ``FirmwareVersion:,...``, ``StartTime:,...``, a copyright line, a blank line), then a
  comma-separated header ``PacketCounter, SampleTimeFine, ..., Acc_X.., Gyr_X..``. ``Acc`` in
  m/s², ``Gyr`` in deg/s (read as such), ``SampleTimeFine`` in µs, wrapping at 2³²
  (about 71.6 min): it becomes the time column in s (unwrapped).
- **OpenSim storage** (``.sto``, e.g. written by OpenSense tools): metadata lines
  (``DataRate=100``, ``DataType=Vec3``, ...) up to ``endheader``, then a tab-separated table
  with a ``time`` column; a ``Vec3`` cell ``x,y,z`` becomes three columns ``<name>_x``,
  ``<name>_y``, ``<name>_z`` (a ``Quaternion`` cell four, ``<name>_w..z``). Columns named
  ``gyr``/``acc`` (or ``angular_velocity``/``linear_acceleration``, or with ``imu1_``/``imu2_``
  prefixes) are then read like any other file.

Other preamble lines before the header are skipped too — ``#``, ``//`` and ``%`` comments,
``key: value`` lines, lines without a field separator — and every skipped line is reported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_FIELD_SEPARATORS = (",", ";", "\t")
_RATE_LINE = re.compile(
    r"(?:update\s*rate|sampling\s*(?:frequency|rate)|sample\s*rate|datarate|rate)\s*[:=]\s*"
    r"([0-9.eE+-]+)\s*(?:hz)?\s*$",
    re.IGNORECASE,
)
_WRAP = 2.0**32
_TICKS = {"xsens-mt": 1e-4, "movella-dot": 1e-6}  # s per SampleTimeFine count
NAMES = {
    "xsens-mt": "Xsens MT Manager export",
    "movella-dot": "Movella DOT export",
    "opensim-sto": "OpenSim storage (.sto)",
}


_HINTS = {
    "opensim-sto": " (an OpenSense table of one quantity? give its angular-velocity and "
    "linear-acceleration files, named so, and --segments IMU1,IMU2)",
}


def describe_format(vendor: str | None) -> str:
    """The layout's name for messages, with a hint where a refusal has a usual cause."""
    if vendor is None:
        return ""
    return NAMES.get(vendor, vendor) + _HINTS.get(vendor, "")


@dataclass
class Preamble:
    """What came before the header row.

    Attributes
    ----------
    skipped : list of (int, str)
        Line number (1-based) and text of every non-blank line skipped.
    comments : list of str
        The ``#`` lines among them.
    delimiter : str or None
        A ``sep=X`` line's separator.
    rate : float or None
        A rate line's value, Hz (``// Update Rate: 100.0Hz``, ``DataRate=100``).
    vendor : str or None
        ``"xsens-mt"``, ``"movella-dot"`` or ``"opensim-sto"``.
    data_type : str or None
        An OpenSim ``DataType=`` value (``"Vec3"``, ``"Quaternion"``).
    """

    skipped: list[tuple[int, str]] = field(default_factory=list)
    comments: list[str] = field(default_factory=list)
    delimiter: str | None = None
    rate: float | None = None
    vendor: str | None = None
    data_type: str | None = None


def _is_key_line(s: str) -> bool:
    """``DeviceTag:,knee`` / ``StartTime: ,2023-...``: a key ending in ``:`` as first field."""
    return re.split(r"[,;\t]", s, maxsplit=1)[0].strip().endswith(":")


def find_header(lines: list[str], sto: bool) -> tuple[int, Preamble]:
    """Index of the header row in ``lines`` (decoded, stripped) and the preamble before it.

    ``sto``: the file is an OpenSim storage file (or has an ``endheader`` line): everything up
    to ``endheader`` is metadata. Returns ``len(lines)`` when there is no header.
    """
    pre = Preamble()
    start = 0
    end_marker = next((i for i, s in enumerate(lines) if s.lower() == "endheader"), None)
    if end_marker is not None and (sto or end_marker < 50):
        pre.vendor = "opensim-sto"
        for i in range(end_marker + 1):
            _note(pre, i, lines[i])
            key, _, value = lines[i].partition("=")
            if key.strip().lower() == "datatype":
                pre.data_type = value.strip()
        start = end_marker + 1
    separated = [any(d in s for d in _FIELD_SEPARATORS) for s in lines]
    for i in range(start, len(lines)):
        s = lines[i]
        if not s:
            continue
        low = s.lower()
        if s.startswith(("#", "//", "%")):
            _note(pre, i, s)
            continue
        if low.startswith("sep=") and len(s) <= 6:
            pre.delimiter = s[4:5] or None
            _note(pre, i, s)
            continue
        later_separated = any(separated[i + 1 : i + 50])
        if (_is_key_line(s) and separated[i]) or (not separated[i] and later_separated):
            _note(pre, i, s)
            continue
        return i, pre
    return len(lines), pre


def _note(pre: Preamble, i: int, s: str) -> None:
    if not s:
        return
    pre.skipped.append((i + 1, s))
    if s.startswith("#"):
        pre.comments.append(s)
    m = _RATE_LINE.search(s.lstrip("#/% ").strip())
    if m and pre.rate is None:
        try:
            pre.rate = float(m.group(1))
        except ValueError:
            pass
    if s.startswith("//"):
        pre.vendor = pre.vendor or "xsens-mt"
    low = s.lower()
    if low.startswith(("devicetag", "sep=")) or "movella dot" in low or "xsens dot" in low:
        pre.vendor = "movella-dot"


def recognise(pre: Preamble, names: list[str], delimiter: str | None) -> str | None:
    """The vendor layout of a table with header ``names``, or None for a plain table."""
    if pre.vendor is not None:
        return pre.vendor
    keys = {n.strip().lower() for n in names}
    if {"packetcounter", "sampletimefine"} <= keys:  # Xsens without its preamble
        return "xsens-mt" if delimiter == "\t" else "movella-dot"
    return None


def sto_names(names: list[str], first_row: str) -> list[str] | None:
    """Column names of an OpenSim table whose cells are vectors (``x,y,z``), or None."""
    cells = first_row.split("\t")
    if len(cells) != len(names) or not any("," in c for c in cells):
        return None
    out = []
    for name, cell in zip(names, cells, strict=True):
        k = cell.count(",") + 1
        letters = {1: [""], 3: ["_x", "_y", "_z"], 4: ["_w", "_x", "_y", "_z"]}.get(k)
        if letters is None:
            return None
        out += [name + suffix for suffix in letters]
    return out


def convert(
    vendor: str, names: list[str], data: FloatArray
) -> tuple[list[str], FloatArray, list[str]]:
    """Apply a vendor layout: time from ``SampleTimeFine``, units of the vendor's columns.

    Returns the new names, data and the sentences saying what was done.
    """
    notes: list[str] = []
    keys = [n.strip().lower() for n in names]
    names = list(names)
    if vendor in _TICKS and "sampletimefine" in keys:
        j = keys.index("sampletimefine")
        ticks = data[:, j]
        if np.isfinite(ticks).any():
            step = np.diff(ticks)
            wraps = np.concatenate(([0.0], np.cumsum(np.where(step < -0.5 * _WRAP, _WRAP, 0.0))))
            data = data.copy()
            data[:, j] = (ticks + wraps) * _TICKS[vendor]
            names[j] = "time [s]"
            unit = "100 µs ticks" if vendor == "xsens-mt" else "µs"
            wrapped = int(np.count_nonzero(step < -0.5 * _WRAP))
            notes.append(
                f"time from SampleTimeFine ({unit})"
                + (f", unwrapped at {wrapped} counter wrap(s)" if wrapped else "")
            )
        else:
            notes.append("SampleTimeFine is empty: no time column")
            names[j] = "SampleTimeFine (empty)"
    if vendor == "movella-dot":
        gyr = [j for j, k in enumerate(keys) if re.fullmatch(r"gyr_[xyz]", k)]
        for j in gyr:
            names[j] = f"{names[j]} [deg/s]"
        if gyr:
            notes.append("Gyr_* read in deg/s and Acc_* in m/s² (the DOT's units)")
    elif vendor == "xsens-mt" and any(re.fullmatch(r"gyr_[xyz]", k) for k in keys):
        notes.append("Gyr_* read in rad/s and Acc_* in m/s² (MT Manager's units)")
    return names, data, notes


def describe_skipped(pre: Preamble) -> str:
    """``"skipped 6 preamble lines (1–6: '// Start Time: ...', ...)"``, or ``""``."""
    if not pre.skipped:
        return ""
    first, last = pre.skipped[0][0], pre.skipped[-1][0]
    shown = ", ".join(repr(s if len(s) <= 30 else s[:27] + "...") for _, s in pre.skipped[:2])
    more = ", ..." if len(pre.skipped) > 2 else ""
    span = f"line {first}" if first == last else f"lines {first}–{last}"
    return f"skipped {len(pre.skipped)} preamble line(s) before the header ({span}: {shown}{more})"
