"""Checks of data read from files: units, full scale, dead sensors and missing samples.

The rule on units, full scale and dead sensors is :mod:`magfree.inputs.plausibility` (the same for
the library and every command); read from a file, a unit contradiction **stops** with a
one-line error that names the file, the columns, the likely unit and the option to give, and
samples beyond full scale or isolated glitches become NaN rows (dropouts), reported by line.
Nothing is converted silently. ``--no-unit-check`` leaves out the unit judgement (e.g. for very
fast machines); the full-scale bound and the dead-sensor check always apply.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
from numpy.typing import NDArray

from ..inputs import plausibility, quality
from ..inputs.dropouts import runs
from ..inputs.quality import MagfreeWarning

FloatArray = NDArray[np.float64]


class DataWarning(MagfreeWarning):
    """Something in the data was handled in a way the user should know about."""


# issue a DataWarning (the CLI prints it as ``magfree: warning: ...``), pointing at the caller's
# caller as quality.warn does (a partial adds no frame)
warn = partial(quality.warn, category=DataWarning)


def screen_imu(
    gyr: FloatArray,
    acc: FloatArray,
    units: tuple[str, str],
    source: str,
    columns: tuple[str, str],
    check: bool,
    where: Callable[[NDArray[np.intp]], str],
    from_header: tuple[bool, bool] = (False, False),
) -> NDArray[np.bool_]:
    """Apply :mod:`magfree.inputs.plausibility` to one sensor read from a file.

    Parameters
    ----------
    gyr, acc : (N, 3) arrays
        The values as read, in ``units`` (gyroscope unit, accelerometer unit).
    source : str
        The file (for messages); ``columns`` the header names of the two groups (``"gx..gz"``).
    check : bool
        Judge the units (False: ``--no-unit-check``).
    where : callable
        Sorted row indices → ``"lines 12–40"``.
    from_header : (bool, bool)
        Whether the gyroscope's and the accelerometer's unit came from the header.

    Returns
    -------
    (N,) bool array
        Rows not to trust (beyond full scale, glitches): the caller makes them NaN.

    Raises
    ------
    ValueError
        For a dead sensor, or values that plainly have another unit (naming the flag to add).
    """
    plausibility.check_alive(gyr, acc, source)
    bad = np.zeros(len(gyr), dtype=bool)
    for x, kind, unit, cols, header in (
        (gyr, "gyr", units[0], columns[0], from_header[0]),
        (acc, "acc", units[1], columns[1], from_header[1]),
    ):
        bad |= plausibility.check_unit(
            x,
            kind,
            unit,
            f"{source}: {plausibility.WHAT[kind]} columns {cols}",
            strict=True,
            check=check,
            flags=True,
            where=where,
            header=header,
        )
    return bad


def report_nan_rows(
    arrays: dict[str, FloatArray], source: str, where: Callable[[NDArray[np.intp]], str]
) -> NDArray[np.bool_]:
    """Warn about samples with NaN values, naming the file, columns and rows; return the mask.

    Parameters
    ----------
    arrays : dict of str to (N, 3) array
        The signals by column-group name (e.g. ``"gyr_x..gyr_z"``).
    source : str
        The file (for the message).
    where : callable
        Turns sorted row indices into text (``"lines 12–40"``).

    Returns
    -------
    (N,) bool array
        True where any of the arrays has a NaN.
    """
    n = len(next(iter(arrays.values())))
    bad = np.zeros(n, dtype=bool)
    cols = []
    for name, a in arrays.items():
        b = ~np.isfinite(a).all(axis=1)
        if b.any():
            cols.append(name)
            bad |= b
    if bad.any():
        starts, stops = runs(bad)
        longest = int((stops - starts).max())
        rows = np.flatnonzero(bad)
        warn(
            f"{source}: {rows.size} sample(s) missing or NaN in {', '.join(cols)} "
            f"({where(rows)}; {len(starts)} gap(s), longest {longest} samples)"
        )
    return bad
