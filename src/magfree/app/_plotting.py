"""Drawing helpers of the report: shaded spans and traces that stay readable when long."""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def shade(ax, t: FloatArray, mask: NDArray[np.bool_], style: dict, label: str | None) -> None:
    """Shade the spans of ``t`` where ``mask`` holds (one legend entry, ``label``)."""
    m = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(m[1:] != m[:-1]).reshape(-1, 2)
    half = 0.5 * (t[1] - t[0]) if len(t) > 1 else 0.0
    for k, (a, b) in enumerate(edges):
        ax.axvspan(t[a] - half, t[b - 1] + half, lw=0, label=label if k == 0 else None, **style)


UNCERTAIN_STYLE = {"facecolor": "#ff7f0e", "alpha": 0.22, "zorder": 0}
MISSING_STYLE = {"facecolor": "none", "edgecolor": "#555555", "hatch": "///", "zorder": 0}

MAX_POINTS = 2000
"""Above this many samples a panel draws each pixel column's range (min–max band) and mean."""

ZOOM_SECONDS = 20.0
"""Length of the zoom panel of the joint angle for recordings longer than 3 × this."""


def binned(t: FloatArray, y: FloatArray, bins: int):
    """Bin centres, min, max and mean of ``y`` over ``bins`` runs of samples (NaN-aware); every
    sample is in a bin."""
    size = -(-len(y) // bins)  # samples per bin; the last bin padded with NaN
    pad = size * bins - len(y)
    tb = np.concatenate((t, np.full(pad, np.nan))).reshape(bins, size)
    yb = np.concatenate((y, np.full(pad, np.nan))).reshape(bins, size)
    with warnings.catch_warnings():  # all-NaN bins stay NaN, silently
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(tb, 1), np.nanmin(yb, 1), np.nanmax(yb, 1), np.nanmean(yb, 1)


def trace(ax, t: FloatArray, y: FloatArray, color: str, lw: float, label=None, **kw) -> None:
    """``y`` over ``t``: plain when short; a min–max band and the mean line when long."""
    if len(y) <= MAX_POINTS:
        ax.plot(t, y, color=color, lw=lw, label=label, **kw)
        return
    tc, lo, hi, mean = binned(t, y, MAX_POINTS // 2)
    ax.fill_between(tc, lo, hi, color=color, alpha=0.25, lw=0)
    ax.plot(tc, mean, color=color, lw=lw, label=label, **kw)


def area(ax, t: FloatArray, y: FloatArray, color: str, alpha: float, zorder: float) -> None:
    """The area from 0 up to the line :func:`trace` draws for ``y`` (when long: to the bins'
    mean, not to their maxima, so that the area's top is the line it is read against)."""
    if len(y) > MAX_POINTS:
        t, _, _, y = binned(t, y, MAX_POINTS // 2)
    ax.fill_between(t, 0.0, y, color=color, alpha=alpha, lw=0, zorder=zorder)
