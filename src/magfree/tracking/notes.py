"""What tracking tells the user: the notes of a run, issued as warnings and kept in the result.

Every note is issued as a :class:`magfree.MagfreeWarning` and returned for
``TrackResult.warnings``, offline and causal alike.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from ..inputs import plausibility, quality
from ..settings import Settings
from ..stages.heading_two_axis import HeadingStart

FloatArray = NDArray[np.float64]


def screen(arrays: dict[str, FloatArray], rate: float, settings: Settings) -> list[str]:
    """Apply :mod:`magfree.inputs.plausibility` to both sensors (in ``arrays``, in place: untrusted
    samples become NaN); its warnings, returned as notes for ``TrackResult.warnings``.

    Raises
    ------
    ValueError
        For a dead sensor.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", quality.MagfreeWarning)
        for i in (1, 2):
            arrays[f"gyr{i}"], arrays[f"acc{i}"] = plausibility.screen_sensor(
                arrays[f"gyr{i}"], arrays[f"acc{i}"], i, rate, settings.check_units
            )
    for w in caught:  # anything else than the rule's notes goes on as it came
        if not issubclass(w.category, quality.MagfreeWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return [str(w.message) for w in caught if issubclass(w.category, quality.MagfreeWarning)]


def input_notes(arrays: dict[str, FloatArray], rate: float) -> list[str]:
    """Warnings about the raw signals (saturation)."""
    return [quality.saturation(name, x, rate) for name, x in arrays.items()]


# The 2-DoF joint's own limit (deg): its one residual angle γ absorbs less of wrong axes than
# the hinge's two. Measured median |γ|: correct axes 0.3–2.5° on the DIODEM universal joints
# (rigid and soft tissue, offline and causal), 3.4° on a simulated one with 6° RMS wobble;
# axis1 and axis2 swapped 4.4–6.8° on DIODEM, 6–7.7° simulated; an axis in the wrong frame 6–7°.
TWO_AXIS_FIT_LIMIT_DEG = 4.0


def fit_limit(settings: Settings, dof: int) -> float:
    """The median residual (deg) above which given axes are said not to fit: the hinge's
    ``Settings.axes.max_hinge_residual_deg``; for ``dof=2`` at most
    :data:`TWO_AXIS_FIT_LIMIT_DEG`."""
    limit = settings.axes.max_hinge_residual_deg
    return limit if dof == 1 else min(limit, TWO_AXIS_FIT_LIMIT_DEG)


def axes_fit(residual: FloatArray, given: bool, limit: float, what: str = "hinge axes") -> str:
    """A note when the axes the user gave do not fit the motion ('' when they do, or were
    estimated): a median constraint residual above the limit at which estimated axes are "not
    a hinge pair" (``limit``, deg: :func:`fit_limit`). Correct hinge axes stay well below it
    (0.5–4.5° on the DIODEM hinges, rigid and soft tissue); a sensor upside down or an axis
    given in the other sensor's frame gives tens of degrees, and a joint angle nobody can trust
    while every other check passes. ``what``: the axes' name in the message ("joint axes": a
    two-axis joint, whose axes are not estimated)."""
    res = residual[np.isfinite(residual)]
    if not given or not res.size:
        return ""
    median = float(np.degrees(np.median(res)))
    return "" if median <= limit else fit_message(median, limit, what)


def fit_message(median: float, limit: float, what: str = "hinge axes") -> str:
    """The note of :func:`axes_fit` for a median residual ``median`` above ``limit`` (deg)."""
    if what == "joint axes":
        check = (
            "check axis1 (in sensor 1's frame) and axis2 (in sensor 2's) against the sensors' "
            "frames (the two axes swapped, an axis in the other sensor's frame) and the zero pose"
        )
    else:
        check = (
            "check axis1/axis2 against the sensors' frames (a sensor upside down, an axis in "
            "the other sensor's frame), or leave them out to estimate them"
        )
    return (
        f"the given {what} do not fit the motion: median constraint residual {median:.1f}° "
        f"(above {limit:g}°, correct axes stay well below): the joint angle is not to be "
        f"trusted; {check}"
    )


def heading_starts(
    starts: list[HeadingStart], delta: FloatArray, rate: float, causal: bool
) -> list[str]:
    """Notes on the global search that starts the 2-DoF heading in each joint segment.

    Raises
    ------
    ValueError
        When no segment's search decided (the motion leaves δ ambiguous everywhere): no
        output to give.
    """
    if not starts:
        return []
    if all(s.ambiguous for s in starts):
        raise ValueError(
            f"heading offset: {starts[0].message()} (or axis1/axis2 or the zero pose do not "
            "fit the joint, which can leave δ ambiguous too): no output"
        )
    out = [f"{s.message()}; no output there" for s in starts if s.ambiguous]
    found = np.isfinite(delta)
    if causal and found.any():
        first = int(np.argmax(found))
        out.append(
            f"heading offset found by the global search after {first / rate:.1f} s "
            "(the 2-DoF constraint needs varied motion to decide); no output before"
        )
    return out


def issue(notes: list[str]) -> tuple[str, ...]:
    """The non-empty notes, each issued as a :class:`magfree.MagfreeWarning`."""
    messages = tuple(m for m in notes if m)
    for m in messages:
        quality.warn(m)
    return messages
