"""OpenSense IMU tables: two OpenSim ``.sto`` files, one quantity each, one column per IMU.

OpenSim's IMU data readers give one table per quantity — ``angular_velocity``,
``linear_accelerations`` (also ``magnetometers``, ``orientations``) — with a ``time`` column and one
``Vec3`` column per IMU, written as OpenSim storage files (metadata up to ``endheader``, tab-
separated, cells ``x,y,z``; :mod:`magfree.io.exports`). magfree reads such a pair: the file whose
name says angular velocity (``angular``, ``gyr``, ``velocit``) is the gyroscope, the one that says
acceleration (``accel``) the accelerometer; ``--segments A,B`` names the IMU columns of sensor 1
and sensor 2 (optional when the tables hold exactly two IMUs). OpenSim's units are SI: rad/s and
m/s² (``--gyr-unit`` / ``--acc-unit`` override; the unit checks apply).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..inputs.plausibility import ACC_UNITS, GYR_UNITS, as_dropouts
from . import checks
from .imu import ImuData, Units
from .table import Table, read_table

_KINDS = {"gyr": ("angular", "gyr", "velocit"), "acc": ("accel",)}


def _kind(path: Path) -> str | None:
    name = path.stem.lower()
    kinds = [k for k, words in _KINDS.items() if any(w in name for w in words)]
    return kinds[0] if len(kinds) == 1 else None


def _imus(table: Table) -> list[str]:
    """The IMU columns of a Vec3 table (``<imu>_x``, ``_y``, ``_z`` after the cells were split)."""
    names = set(table.names)
    return [
        n[:-2] for n in table.names if n.endswith("_x") and {n[:-2] + "_y", n[:-2] + "_z"} <= names
    ]


def is_pair(paths: tuple[Path, ...]) -> bool:
    """Whether ``paths`` are an OpenSense pair: two ``.sto`` files whose names say angular
    velocity and acceleration (cheap: by the names)."""
    if len(paths) != 2 or not all(p.suffix.lower() == ".sto" for p in paths):
        return False
    return sorted(k or "" for k in map(_kind, paths)) == ["acc", "gyr"]


def read_pair(
    paths: tuple[Path, ...], segments: tuple[str, str] | None, units: Units
) -> tuple[ImuData, ImuData]:
    """The two sensors of an OpenSense pair of tables (see the module docstring).

    Raises
    ------
    ValueError
        One line naming the file and what it lacks.
    """
    tables = [read_table(p) for p in paths]
    kinds = [_kind(p) for p in paths]
    by = dict(zip(kinds, tables, strict=True))
    gyr_t, acc_t = by["gyr"], by["acc"]
    imus = [n for n in _imus(gyr_t) if n in _imus(acc_t)]
    if segments is None:
        if len(imus) != 2:
            raise ValueError(
                f"{gyr_t.path}: choose the IMUs of sensor 1 and 2 with --segments A,B "
                f"(IMUs in both tables: {', '.join(imus) or 'none'})"
            )
        segments = (imus[0], imus[1])
    for table in (gyr_t, acc_t):
        missing = [s for s in segments if s not in _imus(table)]
        if missing:
            raise ValueError(
                f"{table.path}: no IMU column {missing[0]!r} (IMUs: "
                f"{', '.join(_imus(table)) or 'none'})"
            )
    times = [_time(t) for t in (gyr_t, acc_t)]
    if len(times[0]) != len(times[1]) or not np.allclose(times[0], times[1], equal_nan=True):
        raise ValueError(
            f"{gyr_t.path}, {acc_t.path}: the two tables have different time columns "
            f"({len(times[0])} and {len(times[1])} rows)"
        )
    gyr_unit = units.gyr or "rad/s"
    acc_unit = units.acc or "m/s^2"
    out = []
    for imu in segments:
        gyr = _vec(gyr_t, imu)
        acc = _vec(acc_t, imu)
        source = f"{gyr_t.path} + {acc_t.path} ({imu})"
        bad = checks.screen_imu(
            gyr,
            acc,
            (gyr_unit, acc_unit),
            source,
            (f"{imu}_x..z", f"{imu}_x..z"),
            units.check,
            gyr_t.where,
        )
        with np.errstate(over="ignore"):  # only untrusted rows can overflow: made NaN
            gyr, acc = as_dropouts(gyr * GYR_UNITS[gyr_unit], acc * ACC_UNITS[acc_unit], bad)
        out.append(
            ImuData(
                source=source,
                t=times[0],
                gyr=np.ascontiguousarray(gyr),
                acc=np.ascontiguousarray(acc),
                mag=None,
                rate=gyr_t.rate_comment(),
                names={
                    "gyr": [f"{imu}_{c}" for c in "xyz"],
                    "acc": [f"{imu}_{c}" for c in "xyz"],
                    "t": ["time"],
                },
                table=gyr_t,
                untrusted=bad if bad.any() else None,
                gyr_unit=gyr_unit,
            )
        )
    return out[0], out[1]


def _time(table: Table) -> np.ndarray:
    keys = [n.strip().lower() for n in table.names]
    if "time" not in keys:
        raise ValueError(f"{table.path}: no 'time' column (an OpenSim table starts with one)")
    return table.data[:, keys.index("time")].copy()


def _vec(table: Table, imu: str) -> np.ndarray:
    return table.data[:, [table.names.index(f"{imu}_{c}") for c in "xyz"]]
