"""Warnings: :class:`MagfreeWarning` and :func:`warn`, which issues every warning of magfree;
and the quality checks they report: saturation, unobservable phases."""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from .dropouts import runs

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

GRAVITY = 9.80665  # m/s², standard gravity: the unit "g" and the saturation floor below
# a flat top below these cannot be a saturated range of a real sensor
MIN_SATURATION = {"gyr": 3.0, "acc": 1.5 * GRAVITY}  # rad/s, m/s²
UNIT = {"gyr": "rad/s", "acc": "m/s²", "mag": ""}


class MagfreeWarning(UserWarning):
    """Something in the input that the user should know about; tracking went on."""


def warn(message: str, category: type[MagfreeWarning] = MagfreeWarning) -> None:
    """Issue ``message`` as a :class:`MagfreeWarning` (or the subclass ``category``) pointing at
    the caller of the library."""
    warnings.warn(message, category, stacklevel=3)


def saturation(name: str, x: FloatArray, rate: float) -> str:
    """One sentence if ``x`` ``(N, 3)`` has flat tops at its extreme value, else "".

    A saturated sensor repeats its full-scale value: two or more consecutive samples equal to
    the largest magnitude in the recording, which must be at least a plausible full scale
    (``MIN_SATURATION``) so that noise-free still periods are not taken for saturation.
    """
    kind = name.rstrip("0123456789")
    if x.size == 0 or kind not in MIN_SATURATION:
        return ""
    peak = float(np.nanmax(np.abs(x))) if np.isnan(x).any() else float(np.abs(x).max())
    if not peak >= MIN_SATURATION[kind]:
        return ""
    finite = np.abs(np.where(np.isfinite(x), x, 0.0))
    at_peak = finite >= peak * (1.0 - 1e-9)
    flat = at_peak[1:] & at_peak[:-1] & (x[1:] == x[:-1])
    if not flat.any():
        return ""
    rows = np.zeros(len(x), dtype=bool)
    rows[1:] |= flat.any(axis=1)
    rows[:-1] |= flat.any(axis=1)
    first = int(np.argmax(rows))
    axes = "".join("xyz"[c] for c in range(x.shape[1]) if flat[:, c].any())
    return (
        f"{name}: flat tops at ±{peak:.4g} {UNIT.get(kind, '')} on axis {axes} in "
        f"{int(rows.sum())} samples (first at {first / rate:.2f} s): the sensor saturates "
        "there, so its orientation is unreliable then"
    )


def unobservable_phases(
    rating: FloatArray,
    observability: FloatArray,
    rest: BoolArray,
    rate: float,
    threshold: float = 0.25,
    min_duration: float = 2.0,
    vertical: str = "hinge axis near vertical",
) -> list[tuple[float, float, str]]:
    """Phases in which the heading offset was held for lack of information.

    Parameters
    ----------
    rating : (N,) array
        Certainty of δ, 0..1.
    observability : (N,) array
        Product of the horizontal projections of the two axes, 0..1 (``|z|``).
    rest : (N,) bool array
        Both sensors at rest.
    rate : float
        Hz.
    threshold, min_duration : float
        A phase is at least ``min_duration`` s with the rating below ``threshold``.
    vertical : str
        The reason given when the axes were near vertical (the joint type's words).

    Returns
    -------
    list of (start_s, end_s, reason)
    """
    low = np.nan_to_num(rating, nan=1.0) < threshold
    starts, stops = runs(low)
    out = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):  # one step per phase
        if (b - a) / rate < min_duration:
            continue
        if rest[a:b].mean() > 0.5:
            reason = "both sensors at rest"
        elif np.nanmean(observability[a:b]) < 0.25:  # axis within about 30° of vertical
            reason = vertical
        else:
            reason = "little information about the heading"
        out.append((a / rate, b / rate, reason))
    return out


def describe_phases(phases: list[tuple[float, float, str]]) -> str:
    """One sentence for the warning on unobservable phases, or ""."""
    if not phases:
        return ""
    listed = "; ".join(f"{a:.1f}–{b:.1f} s ({b - a:.1f} s, {why})" for a, b, why in phases)
    return (
        f"heading offset not observable in {len(phases)} phase(s), held there with a low "
        f"rating: {listed}"
    )
