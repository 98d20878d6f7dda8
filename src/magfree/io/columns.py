"""Column names of IMU CSV files: normalisation, the usual aliases, and units in headers.

A header name is matched case-insensitively after normalisation: quotes removed, a unit in
brackets (``gyr_x [deg/s]``, ``Acc_X (g)``) taken off and kept, runs of spaces, dots, dashes and
slashes turned into ``_``. The quantities and their accepted spellings are:

=========  ==========================================================================
quantity   accepted names (then ``_x``/``_y``/``_z``, or ``x``/``y``/``z`` glued on)
=========  ==========================================================================
``gyr``    gyr, gyro, gyroscope, angular_velocity, angvel, omega, g (``gx``)
``acc``    acc, accel, accelerometer, (linear_)acceleration, a (``ax``)
``mag``    mag, magn, magnetometer, magnetic_field, m (``mx``)
``quat``   q, quat, quaternion, orientation, then ``_w``.. ``_z`` or ``_0``.. ``_3`` (w first)
``t``      t, time, timestamp, times, seconds, sec, time_s, t_s, timestamp_s, elapsed_time
=========  ==========================================================================

A unit may also follow the name after ``_`` (``gyr_x_dps``, ``time_ms``). ``FreeAcc_X`` and similar
derived quantities are not accelerometer columns and are not matched.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

VECTOR_PREFIXES: dict[str, tuple[str, ...]] = {
    "gyr": ("gyr", "gyro", "gyros", "gyroscope", "angular_velocity", "angvel", "omega", "g"),
    "acc": ("acc", "accel", "accelerometer", "acceleration", "linear_acceleration", "a"),
    "mag": ("mag", "magn", "magnetometer", "magnetic_field", "m"),
}
QUAT_PREFIXES = ("q", "quat", "quaternion", "orientation")
TIME_NAMES = (
    "t",
    "time",
    "timestamp",
    "times",
    "seconds",
    "sec",
    "time_s",
    "t_s",
    "timestamp_s",
    "elapsed_time",
)
SENSOR_PREFIXES = {1: ("imu1", "sensor1", "s1"), 2: ("imu2", "sensor2", "s2")}

# unit spellings (normalised: lower case, "°" → "deg", "^" and "²" dropped) → canonical unit
UNIT_ALIASES: dict[str, str] = {
    "rad/s": "rad/s",
    "rad_s": "rad/s",
    "rads": "rad/s",
    "rps": "rad/s",
    "deg/s": "deg/s",
    "deg_s": "deg/s",
    "dps": "deg/s",
    "degs": "deg/s",
    "m/s2": "m/s^2",
    "m_s2": "m/s^2",
    "ms2": "m/s^2",
    "mps2": "m/s^2",
    "m/s/s": "m/s^2",
    "g": "g",
    "mg": "mg",
    "s": "s",
    "sec": "s",
    "ms": "ms",
    "us": "us",
    "µs": "us",
    "ns": "ns",
}
UNITS_OF = {
    "gyr": ("rad/s", "deg/s"),
    "acc": ("m/s^2", "g", "mg"),
    "t": ("s", "ms", "us", "ns"),
}

_BRACKET = re.compile(r"\s*[\[({]\s*([^\])}]*)\s*[\])}]\s*$")
_SEPARATORS = re.compile(r"[\s.\-/]+")


def canonical_unit(text: str) -> str | None:
    """The canonical unit for a spelling (``"dps"`` → ``"deg/s"``), or None if unknown."""
    s = text.strip().lower().replace("°", "deg").replace("^", "").replace("²", "2")
    s = s.replace(" ", "")
    return UNIT_ALIASES.get(s)


@dataclass(frozen=True)
class ColumnName:
    """A header name taken apart: ``key`` to match on, and the unit written in the header."""

    original: str
    key: str
    unit: str | None


def parse_name(name: str) -> ColumnName:
    """Normalise a header name: lower case, unit in brackets split off, separators → ``_``."""
    original = name
    s = name.strip().strip("\"'").strip()
    unit = None
    m = _BRACKET.search(s)
    if m:
        unit = canonical_unit(m.group(1))
        s = s[: m.start()]
    key = _SEPARATORS.sub("_", s.strip().lower()).strip("_")
    return ColumnName(original=original, key=key, unit=unit)


def _split_unit_suffix(key: str, allowed: tuple[str, ...]) -> tuple[str, str | None]:
    """``gyr_x_dps`` → (``gyr_x``, ``deg/s``) when the suffix is a unit in ``allowed``."""
    parts = key.split("_")
    for n in (2, 1):  # "deg_s" before "s"
        if len(parts) > n:
            unit = canonical_unit("_".join(parts[-n:]))
            if unit in allowed:
                return "_".join(parts[:-n]), unit
    return key, None


def vector_component(key: str) -> tuple[str, int, str | None] | None:
    """``(quantity, axis index, unit from a suffix)`` of a vector column key, or None.

    >>> vector_component("gyro_x")
    ('gyr', 0, None)
    >>> vector_component("accz")
    ('acc', 2, None)
    """
    for quantity, prefixes in VECTOR_PREFIXES.items():
        base, unit = _split_unit_suffix(key, UNITS_OF.get(quantity, ()))
        for prefix in prefixes:
            for axis, letter in enumerate("xyz"):
                if base in (f"{prefix}_{letter}", f"{prefix}{letter}"):
                    return quantity, axis, unit
    return None


def quat_component(key: str) -> int | None:
    """Index 0..3 (w, x, y, z) of a quaternion column key, or None."""
    for prefix in QUAT_PREFIXES:
        for index, letters in enumerate(("w0", "x1", "y2", "z3")):
            for letter in letters:
                if key in (f"{prefix}_{letter}", f"{prefix}{letter}"):
                    return index
    return None


def time_column(key: str) -> str | None:
    """The unit (``"s"`` when none is written) if ``key`` names a time column, else None."""
    if key in TIME_NAMES:
        return "s"
    base, unit = _split_unit_suffix(key, UNITS_OF["t"])
    if unit is not None and base in TIME_NAMES:
        return unit
    return None


def strip_sensor_prefix(key: str) -> tuple[int | None, str]:
    """``imu2_gyr_x`` → (2, ``gyr_x``); a key without a sensor prefix → (None, key)."""
    for sensor, prefixes in SENSOR_PREFIXES.items():
        for prefix in prefixes:
            if key.startswith(prefix + "_"):
                return sensor, key[len(prefix) + 1 :]
    return None, key


_WHAT = {"gyr": "gyroscope", "acc": "accelerometer", "mag": "magnetometer"}


def inventory(names: list[str], sensor: int | None = None) -> dict[str, list[str]]:
    """The header names that were recognised, by quantity (``gyr``, ``acc``, ``mag``,
    ``quat``, ``t``), for one sensor (``imu{sensor}_`` prefix) or unprefixed names."""
    found: dict[str, list[str]] = {"gyr": [], "acc": [], "mag": [], "quat": [], "t": []}
    for name in names:
        prefix, key = strip_sensor_prefix(parse_name(name).key)
        if prefix is not None and prefix != sensor:
            continue
        comp = vector_component(key)
        if comp is not None and (sensor is None or prefix == sensor):
            found[comp[0]].append(name)
        elif quat_component(key) is not None:
            found["quat"].append(name)
        elif time_column(key) is not None:
            found["t"].append(name)
    return found


def missing_message(
    path: object, names: list[str], sensor: int | None, quantity: str, axis: int, fmt: str = ""
) -> str:
    """One line for a file that lacks a column: what was looked for, what was found, what is
    missing, and the header (its first names)."""
    prefix = f"imu{sensor}_" if sensor else ""
    letter = "xyz"[axis]
    spellings = [f"{prefix}{quantity}_{letter}"]
    if not sensor:
        spellings += [f"{p.capitalize()}_{letter.upper()}" for p in VECTOR_PREFIXES[quantity][1:3]]
    found = inventory(names, sensor)
    have = [
        f"{_WHAT.get(q, 'time' if q == 't' else 'quaternion')} {', '.join(v)}"
        for q, v in found.items()
        if v
    ]
    axes_found = {
        q: {vector_component(strip_sensor_prefix(parse_name(n).key)[1])[1] for n in found[q]}
        for q in ("gyr", "acc")
    }
    missing = [
        f"{_WHAT[q]} {c}"
        for q in ("gyr", "acc")
        for i, c in enumerate("xyz")
        if i not in axes_found[q]
    ]
    header = ", ".join(names[:10]) + (", ..." if len(names) > 10 else "")
    return (
        f"{path}: no {_WHAT[quantity]} column for {letter} (looked for {' / '.join(spellings)}, "
        f"any case){f' in this {fmt}' if fmt else ''}; found: {'; '.join(have) or 'nothing usable'}"
        f"; missing: {', '.join(missing)}; the header has: {header}"
    )
